#include "colonsim/integrator.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>

#include <omp.h>

namespace colonsim {

double EnergyReport::kinetic_total() const {
  double s = 0.0;
  for (double v : kinetic_j) s += v;
  return s;
}

double EnergyReport::internal_total() const {
  double s = 0.0;
  for (double v : internal_j) s += v;
  return s;
}

Integrator::Integrator(Model& model, IntegratorSettings settings) : m_(model), s_(settings) {
  s_.threads = std::max(1, s_.threads);
  s_.chunk = std::max<std::size_t>(1, s_.chunk);
  s_.node_chunk = std::max<std::size_t>(1, s_.node_chunk);
  s_.dt_update_interval = std::max(1, s_.dt_update_interval);
}

Result<Ok> Integrator::evaluate_forces(bool want_stiffness) {
  const std::size_t n = m_.nodes.size();
  StepContext ctx;
  ctx.t_s = t_;
  ctx.dt_s = dt_;
  ctx.step = steps_;
  ctx.want_stiffness = want_stiffness;
  ctx.nodes = &m_.nodes;
  ctx.inverse_mass = inv_mass_.data();
  for (auto& c : m_.forces) {
    auto r = c->prepare(ctx);
    if (!r) return r.error();
  }
  const std::size_t chunk = s_.chunk;
  auto& forces = m_.forces;
  const std::size_t nchunk = s_.node_chunk;
  const long nnch = static_cast<long>((n + nchunk - 1) / nchunk);
  double* kp = want_stiffness ? k_.data() : nullptr;
  double* rp = want_stiffness ? rate_.data() : nullptr;
  int team = 1;
  std::optional<Error> failed;
  // One parallel region per evaluation: the contributors' phases, their serial finish() (one
  // thread, after a barrier), then the node gather, each work-shared over fixed chunks.
#pragma omp parallel num_threads(s_.threads)
  {
#pragma omp master
    team = omp_get_num_threads();
    // Contributors are independent: the last phase of each ends without a barrier (nowait);
    // the phases of one contributor are separated by the barrier of `omp for`.
    for (auto& c : forces) {
      const int np = std::max(1, c->num_phases());
      for (int p = 0; p < np; ++p) {
        const std::size_t ni = c->phase_items(p);
        const long nch = static_cast<long>((ni + chunk - 1) / chunk);
        if (p + 1 < np) {
#pragma omp for schedule(static)
          for (long ch = 0; ch < nch; ++ch) {
            const std::size_t b = static_cast<std::size_t>(ch) * chunk;
            c->compute_phase(ctx, p, b, std::min(ni, b + chunk));
          }
        } else {
#pragma omp for schedule(static) nowait
          for (long ch = 0; ch < nch; ++ch) {
            const std::size_t b = static_cast<std::size_t>(ch) * chunk;
            c->compute_phase(ctx, p, b, std::min(ni, b + chunk));
          }
        }
      }
    }
#pragma omp barrier
#pragma omp single
    {
      threads_used_ = std::max(threads_used_, team);
      for (auto& c : m_.forces) {
        auto r = c->finish(ctx);
        if (!r) {
          failed = r.error();
          break;
        }
      }
    }  // implicit barrier: every thread sees `failed`
    if (!failed) {
#pragma omp for schedule(static)
      for (long ch = 0; ch < nnch; ++ch) {
        const std::size_t b = static_cast<std::size_t>(ch) * nchunk, e = std::min(n, b + nchunk);
        for (std::size_t i = b; i < e; ++i) {
          fc_[i].setZero();
          fd_[i].setZero();
          fext_[i].setZero();
          pdrv_[i] = 0.0;
          if (kp != nullptr) kp[i] = 0.0;
          if (rp != nullptr) rp[i] = 0.0;
        }
        for (const auto& c : forces) {
          ForceTarget out;
          out.conservative = c->kind() == ForceKind::kExternal ? fext_.data() : fc_.data();
          out.dissipative = fd_.data();
          out.stiffness = kp;
          out.damping_rate = rp;
          out.drive_power = pdrv_.data();
          c->gather(ctx, b, e, out);
        }
        for (std::size_t i = b; i < e; ++i) f_[i] = fc_[i] + fd_[i] + fext_[i];
      }
    }
  }
  if (failed) return *failed;
  return Ok{};
}

void Integrator::update_inverse_mass() {
  const std::size_t n = m_.nodes.size();
  inv_mass_.resize(n);
  for (std::size_t i = 0; i < n; ++i)
    inv_mass_[i] = constrained_[i] == 2 ? 0.0 : 1.0 / m_.nodes.mass[i];
}

Result<Ok> Integrator::update_stable_dt(bool conserve_momentum) {
  const std::size_t n = m_.nodes.size();
  auto& mass = m_.nodes.mass;
  const double two_s = 2.0 * s_.dt_safety;
  // Per node, omega^2 = k/m and a = r/2 (r the explicit damping rate, 1/s). Stiffness:
  // dt = safety 2 / max omega. Explicit dampers: the damped limit 2 / (sqrt(omega^2 + a^2) + a)
  // (BLM 2014 §6.2, (2/omega)(sqrt(1 + zeta^2) - zeta)) times kDampedStepFraction. The smaller
  // wins; weak damping (zeta < 1/8 at safety 0.8) leaves the step as it was.
  double w2max = 0.0, lim_damped = 0.0;
  bool mass_changed = false;
  for (std::size_t i = 0; i < n; ++i) {
    const double a = 0.5 * rate_[i];
    if (constrained_[i] == 2 || (!(k_[i] > 0.0) && !(a > 0.0))) continue;  // 2: fixed or driven
    if (s_.mass_scaling_dt_s > 0.0) {
      // The target is set on the stiffness alone, omega = 2 s / dt_ms; a damper then shortens the
      // step below dt_ms by the factor 1 / (sqrt(1 + zeta^2) + zeta), zeta = a / omega.
      const double need = k_[i] * (s_.mass_scaling_dt_s / two_s) * (s_.mass_scaling_dt_s / two_s);
      if (need > mass[i]) {
        // Momentum-conserving: v <- v m_old / m_new; the kinetic energy this removes,
        // 1/2 m_old |v|^2 (1 - m_old / m_new), is booked in mass_scaling_j_ (adding mass at
        // an unchanged velocity would create 1/2 dm |v|^2 that no force paid for). At t = 0
        // the initial velocities are kept (E0 is measured after).
        if (conserve_momentum) {
          const double ratio = mass[i] / need;
          Vec3& v = m_.nodes.v[i];
          mass_scaling_j_ += 0.5 * mass[i] * v.squaredNorm() * (1.0 - ratio);
          v *= ratio;
        }
        added_mass_ += need - mass[i];
        added_body_[m_.nodes.body[i]] += need - mass[i];
        mass[i] = need;
        mass_changed = true;
      }
    }
    const double w2 = k_[i] > 0.0 ? k_[i] / mass[i] : 0.0;
    w2max = std::max(w2max, w2);
    if (a > 0.0) lim_damped = std::max(lim_damped, std::sqrt(w2 + a * a) + a);
  }
  if (!std::isfinite(w2max) || !std::isfinite(lim_damped))
    return Error{"nan", "stable time step: stiffness or damping is not finite"};
  dt_stable_ = w2max > 0.0 ? two_s / std::sqrt(w2max) : s_.dt_max_s;
  if (lim_damped > 0.0) dt_stable_ = std::min(dt_stable_, 2.0 * kDampedStepFraction / lim_damped);
  // Contributors' own limits (contact dashpots), with the masses after mass scaling. Only mass
  // scaling changes the masses after initialize(), so 1/m is refreshed only when it did.
  if (mass_changed || inv_mass_.size() != n) update_inverse_mass();
  for (const auto& c : m_.forces) {
    const double lim = c->stable_dt_limit_s(inv_mass_.data());
    if (std::isnan(lim))
      return Error{"nan", "stable time step of '" + c->name() + "' is not finite"};
    if (lim < std::numeric_limits<double>::infinity())
      dt_stable_ = std::min(dt_stable_, kDampedStepFraction * lim);
  }
  if (!std::isfinite(dt_stable_))
    return Error{"invalid_model", "no stiffness and no dt_max_s: the time step is undefined"};
  if (dt_stable_ < s_.dt_min_s)
    return Error{"dt_collapse", "stable time step " + std::to_string(dt_stable_) +
                                    " s fell below dt_min_s " + std::to_string(s_.dt_min_s) + " s"};
  for (std::size_t b = 0; b < added_body_.size(); ++b) {
    if (added_body_[b] > s_.max_added_mass_fraction * body_mass_[b]) {
      const std::string name = b < m_.body_names.size() ? m_.body_names[b] : std::to_string(b);
      return Error{"mass_scaling_excessive",
                   "mass scaling added " + std::to_string(added_body_[b]) + " kg to body '" + name +
                       "' of " + std::to_string(body_mass_[b]) + " kg (limit " +
                       std::to_string(100.0 * s_.max_added_mass_fraction) +
                       " % of its mass) at t = " + std::to_string(t_) +
                       " s: the mass-scaling step is too long for this model; shorten it"};
    }
  }
  return Ok{};
}

Result<Ok> Integrator::initialize() {
  const std::size_t n = m_.nodes.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!(m_.nodes.mass[i] > 0.0))
      return Error{"invalid_model", "node " + std::to_string(i) + " has no mass"};
  }
  for (auto* a : {&f_, &fc_, &fd_, &fext_, &fext_prev_, &fdis_prev_, &r_prev_, &dx_prev_})
    a->assign(n, Vec3::Zero());
  pdrv_.assign(n, 0.0);
  pdrv_prev_.assign(n, 0.0);
  k_.assign(n, 0.0);
  rate_.assign(n, 0.0);
  body_mass_.assign(m_.body_names.size(), 0.0);
  added_body_.assign(m_.body_names.size(), 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const int b = m_.nodes.body[i];
    if (b < 0 || static_cast<std::size_t>(b) >= body_mass_.size())
      return Error{"invalid_model", "node " + std::to_string(i) + " has no body"};
    body_mass_[b] += m_.nodes.mass[i];
  }
  added_mass_ = 0.0;
  constrained_.assign(n, 0);
  for (int i : m_.fixed_nodes) constrained_.at(i) = 2;
  for (const auto& p : m_.prescribed)
    for (int i : p.nodes)
      constrained_.at(i) = p.axis.isZero() ? char{2} : std::max(constrained_.at(i), char{1});
  for (const auto& d : m_.direction_constraints)
    for (int i : d.nodes) constrained_.at(i) = std::max(constrained_.at(i), char{1});
  // Per-node constraint ops (CSR), in the order they apply: direction constraints, prescribed,
  // fixed, each in model order. op = 4 index + kind (0 direction, 1 prescribed, 2 fixed).
  std::vector<std::pair<int, int>> ops;  // (node, op)
  for (std::size_t k = 0; k < m_.direction_constraints.size(); ++k)
    for (int i : m_.direction_constraints[k].nodes) ops.emplace_back(i, 4 * static_cast<int>(k));
  for (std::size_t k = 0; k < m_.prescribed.size(); ++k)
    for (int i : m_.prescribed[k].nodes) ops.emplace_back(i, 4 * static_cast<int>(k) + 1);
  for (int i : m_.fixed_nodes) ops.emplace_back(i, 2);
  std::stable_sort(ops.begin(), ops.end(),
                   [](const auto& x, const auto& y) { return x.first < y.first; });
  cons_off_.assign(n + 1, 0);
  cons_op_.clear();
  for (const auto& [i, op] : ops) {
    ++cons_off_[i + 1];
    cons_op_.push_back(op);
  }
  for (std::size_t i = 0; i < n; ++i) cons_off_[i + 1] += cons_off_[i];
  dir_active_.assign(m_.direction_constraints.size(), 0);
  presc_v_.assign(m_.prescribed.size(), Vec3::Zero());
  t_ = 0.0;
  steps_ = 0;
  dt_prev_ = 0.0;
  dt_ = 0.0;
  update_inverse_mass();
  auto r = evaluate_forces(true);
  if (!r) return r;
  r = update_stable_dt(false);
  if (!r) return r;
  dt_ = std::min(dt_stable_, s_.dt_max_s);
  // Energies at t = 0.
  last_ = EnergyReport{};
  const std::size_t nb = m_.body_names.size();
  last_.kinetic_j.assign(nb, 0.0);
  last_.internal_j.assign(nb, 0.0);
  for (std::size_t i = 0; i < n; ++i)
    last_.kinetic_j[m_.nodes.body[i]] += 0.5 * m_.nodes.mass[i] * m_.nodes.v[i].squaredNorm();
  fill_potentials(last_);
  e0_ = last_.kinetic_total() + last_.internal_total() + last_.contact_j;
  last_.initial_j = e0_;
  last_.energy_scale_j = std::abs(e0_);  // imbalance_j = 0 at t = 0
  damping_j_ = ext_work_j_ = mass_scaling_j_ = 0.0;
  initialized_ = true;
  return Ok{};
}

void Integrator::fill_potentials(EnergyReport& e) const {
  e.contact_j = 0.0;
  for (const auto& c : m_.forces) {
    if (c->kind() == ForceKind::kInternal && c->body() >= 0 &&
        static_cast<std::size_t>(c->body()) < e.internal_j.size())
      e.internal_j[c->body()] += c->potential_energy();
    else if (c->kind() == ForceKind::kContact)
      e.contact_j += c->potential_energy();
  }
}

Result<Ok> Integrator::step() {
  if (!initialized_) {
    auto r = initialize();
    if (!r) return r;
  }
  auto& nd = m_.nodes;
  const std::size_t n = nd.size();
  const double h = steps_ == 0 ? 0.5 * dt_ : 0.5 * (dt_prev_ + dt_);
  const double a = s_.damping_per_s;
  const double c1 = (1.0 - 0.5 * a * h) / (1.0 + 0.5 * a * h), c2 = h / (1.0 + 0.5 * a * h);
  const std::size_t chunk = s_.node_chunk;
  const long nch = static_cast<long>((n + chunk - 1) / chunk);
  // Constraint values of this step (serial, one per constraint).
  const double th = t_ + 0.5 * dt_;
  for (std::size_t k = 0; k < m_.direction_constraints.size(); ++k) {
    const auto& d = m_.direction_constraints[k];
    dir_active_[k] = t_ >= d.t0_s && t_ < d.t1_s ? 1 : 0;
  }
  for (std::size_t k = 0; k < m_.prescribed.size(); ++k) {
    const auto& p = m_.prescribed[k];
    presc_v_[k] = p.displacement_m ? Vec3((p.displacement_m(t_ + dt_) - p.displacement_m(t_)) / dt_)
                  : p.velocity_m_s ? p.velocity_m_s(th)
                                   : Vec3::Zero();
  }
  // One pass per node: free update of v(n+1/2), the node's constraints in model order
  // (direction constraints, prescribed, fixed), the reaction, energy increments over
  // [x(n-1), x(n)], position update.
  const std::size_t nb = m_.body_names.size();
  const std::size_t stride = nb + 3;
  chunk_scratch_.assign(static_cast<std::size_t>(nch) * stride, 0.0);
  const double dt = dt_;
  const double dtp = dt_prev_;  // s, t(n) - t(n-1): the step that produced x(n) (0 at step 0)
  bool bad = false;
  int team = 1;
#pragma omp parallel for schedule(static) num_threads(s_.threads) reduction(||     \
                                                                            : bad) \
    reduction(max                                                                  \
              : team)
  for (long ch = 0; ch < nch; ++ch) {
    team = std::max(team, omp_get_num_threads());
    const std::size_t b = static_cast<std::size_t>(ch) * chunk, e = std::min(n, b + chunk);
    double* acc = &chunk_scratch_[static_cast<std::size_t>(ch) * stride];
    for (std::size_t i = b; i < e; ++i) {
      const double m = nd.mass[i];
      const Vec3 vm = nd.v[i];
      Vec3 vp = c1 * vm + (c2 / m) * f_[i];
      // m (v+ - v-) / h = f + r - a m (v+ + v-) / 2  =>  r = m (v+ - v_free) / c2.
      // r_prev_ stays zero on unconstrained nodes.
      Vec3 r = Vec3::Zero();
      if (constrained_[i] != 0) {
        const Vec3 vfree = vp;
        for (int k = cons_off_[i]; k < cons_off_[i + 1]; ++k) {
          const int op = cons_op_[k], idx = op >> 2;
          if ((op & 3) == 0) {
            if (dir_active_[idx] != 0) {
              const Vec3& d = m_.direction_constraints[idx].direction;
              vp -= vp.dot(d) * d;
            }
          } else if ((op & 3) == 1) {
            const auto& p = m_.prescribed[idx];
            if (p.axis.isZero())
              vp = presc_v_[idx];
            else
              vp += (presc_v_[idx].dot(p.axis) - vp.dot(p.axis)) * p.axis;
          } else {
            vp.setZero();
          }
        }
        r = (m / c2) * (vp - vfree);
        r_prev_[i] = r;
      }
      nd.v[i] = vp;
      const Vec3 fdis = fd_[i] - (a * m * 0.5) * (vm + vp);
      const Vec3 dx = dx_prev_[i];  // x(n) - x(n-1) (not dtp v(n-1/2): mass scaling rescales v)
      // Work of a moving frame through a relative damper (ForceTarget::drive_power), trapezoidal
      // over [t(n-1), t(n)]: external work; the dissipation is the rest of the force's work.
      const double wdrv = (0.5 * dtp) * (pdrv_prev_[i] + pdrv_[i]);
      acc[nd.body[i]] += 0.5 * m * vm.dot(vp);
      // Loads: trapezoidal rule over [x(n-1), x(n)]. Reactions may be impulsive: exact discrete
      // work r(n) . (v(n-1/2) + v(n+1/2)) h / 2 of the central-difference update.
      acc[nb] += 0.5 * (fext_prev_[i] + fext_[i]).dot(dx) + (0.5 * h) * r.dot(vm + vp) + wdrv;
      acc[nb + 1] += wdrv - 0.5 * (fdis_prev_[i] + fdis).dot(dx);
      fdis_prev_[i] = fdis;
      dx_prev_[i] = dt * vp;
      nd.x[i] += dx_prev_[i];
      if (!std::isfinite(nd.x[i].x() + nd.x[i].y() + nd.x[i].z())) bad = true;
    }
  }
  fext_prev_.swap(fext_);  // fext_prev_ = f_ext(n); fext_ is refilled by evaluate_forces()
  pdrv_prev_.swap(pdrv_);  // pdrv_ is cleared and refilled by evaluate_forces()
  EnergyReport rep;
  rep.t_s = t_;
  rep.kinetic_j.assign(nb, 0.0);
  rep.internal_j.assign(nb, 0.0);
  double dw = 0.0, dd = 0.0;
  for (long ch = 0; ch < nch; ++ch) {
    const double* acc = &chunk_scratch_[static_cast<std::size_t>(ch) * stride];
    for (std::size_t k = 0; k < nb; ++k) rep.kinetic_j[k] += acc[k];
    dw += acc[nb];
    dd += acc[nb + 1];
  }
  ext_work_j_ += dw;
  damping_j_ += dd;
  fill_potentials(rep);  // potentials of the evaluation at x(n)
  rep.damping_j = damping_j_;
  rep.mass_scaling_j = mass_scaling_j_;
  rep.external_work_j = ext_work_j_;
  rep.initial_j = e0_;
  const double etot =
      rep.kinetic_total() + rep.internal_total() + rep.contact_j + damping_j_ + mass_scaling_j_;
  rep.imbalance_j = std::abs(etot - ext_work_j_ - e0_);
  rep.energy_scale_j = std::max({std::abs(ext_work_j_), std::abs(etot), std::abs(e0_)});
  rep.balance_error = rep.imbalance_j / std::max(rep.energy_scale_j, 1e-300);
  last_ = std::move(rep);
  threads_used_ = std::max(threads_used_, team);
  if (bad) return Error{"nan", "non-finite node position at t = " + std::to_string(t_) + " s"};
  if (s_.unstable_kinetic_factor > 0.0) {
    for (std::size_t b = 0; b < nb; ++b) {
      if (last_.kinetic_j[b] < -s_.unstable_kinetic_factor * last_.energy_scale_j)
        return Error{"unstable", "explicit step unstable at t = " + std::to_string(t_) +
                                     " s: the kinetic energy 1/2 m v(n-1/2).v(n+1/2) of body '" +
                                     m_.body_names[b] + "' is " +
                                     std::to_string(last_.kinetic_j[b]) +
                                     " J, velocities flip sign every step and grow (energy scale " +
                                     std::to_string(last_.energy_scale_j) + " J)"};
    }
  }

  t_ += dt_;
  ++steps_;
  dt_prev_ = dt_;
  const bool update = steps_ % s_.dt_update_interval == 0;
  auto r = evaluate_forces(update);
  if (!r) return r;
  if (update) {
    r = update_stable_dt(true);
    if (!r) return r;
    dt_ = std::min(dt_stable_, s_.dt_max_s);
  }
  return Ok{};
}

Result<Ok> Integrator::advance_to(double t_end_s, const std::function<bool()>& after_step) {
  if (!initialized_) {
    auto r = initialize();
    if (!r) return r;
  }
  while (t_ < t_end_s * (1.0 - 1e-12)) {
    auto r = step();
    if (!r) return r;
    if (after_step && !after_step()) break;
  }
  return Ok{};
}

namespace {

void save_report(StateWriter& w, const EnergyReport& e) {
  for (double v : {e.t_s, e.contact_j, e.damping_j, e.external_work_j, e.mass_scaling_j,
                   e.initial_j, e.imbalance_j, e.energy_scale_j, e.balance_error})
    w.f64(v);
  w.vec(e.kinetic_j);
  w.vec(e.internal_j);
}

bool restore_report(StateReader& r, EnergyReport& e, std::size_t nb) {
  for (double* v : {&e.t_s, &e.contact_j, &e.damping_j, &e.external_work_j, &e.mass_scaling_j,
                    &e.initial_j, &e.imbalance_j, &e.energy_scale_j, &e.balance_error})
    r.f64(*v);
  r.vec_n(e.kinetic_j, nb);
  r.vec_n(e.internal_j, nb);
  return r.ok();
}

}  // namespace

void Integrator::save_state(StateWriter& w) const {
  w.tag("integrator");
  w.u64(m_.nodes.size());
  w.u64(m_.forces.size());
  for (double v :
       {t_, dt_, dt_prev_, dt_stable_, added_mass_, damping_j_, ext_work_j_, e0_, mass_scaling_j_})
    w.f64(v);
  w.i64(steps_);
  w.i64(threads_used_);
  w.vec3s(m_.nodes.x);
  w.vec3s(m_.nodes.v);
  w.vec(m_.nodes.mass);
  for (const auto* a : {&f_, &fc_, &fd_, &fext_, &fext_prev_, &fdis_prev_, &r_prev_, &dx_prev_})
    w.vec3s(*a);
  w.vec(pdrv_);
  w.vec(pdrv_prev_);
  w.vec(k_);
  w.vec(rate_);
  w.vec(added_body_);
  w.vec(inv_mass_);
  w.vec(dir_active_);
  save_report(w, last_);
  for (const auto& c : m_.forces) {
    w.tag(c->name());
    c->save_state(w);
  }
  w.tag("integrator_end");
}

Result<Ok> Integrator::restore_state(StateReader& r) {
  auto bad = [&](const std::string& what) {
    return Error{"invalid_checkpoint",
                 "integrator state: " + what + (r.error().empty() ? "" : ": " + r.error())};
  };
  if (!initialized_) return bad("the integrator is not initialised");
  const std::size_t n = m_.nodes.size(), nb = m_.body_names.size();
  std::size_t n_saved = 0, nf_saved = 0;
  if (!r.tag("integrator") || !r.u64(n_saved) || !r.u64(nf_saved)) return bad("no header");
  if (n_saved != n || nf_saved != m_.forces.size()) return bad("another model");
  for (double* v : {&t_, &dt_, &dt_prev_, &dt_stable_, &added_mass_, &damping_j_, &ext_work_j_,
                    &e0_, &mass_scaling_j_})
    r.f64(*v);
  long long threads = 0;
  r.i64(steps_);
  r.i64(threads);
  threads_used_ = std::max(threads_used_, static_cast<int>(threads));
  r.vec3s_n(m_.nodes.x, n);
  r.vec3s_n(m_.nodes.v, n);
  r.vec_n(m_.nodes.mass, n);
  for (auto* a : {&f_, &fc_, &fd_, &fext_, &fext_prev_, &fdis_prev_, &r_prev_, &dx_prev_})
    r.vec3s_n(*a, n);
  r.vec_n(pdrv_, n);
  r.vec_n(pdrv_prev_, n);
  r.vec_n(k_, n);
  r.vec_n(rate_, n);
  r.vec_n(added_body_, nb);
  r.vec_n(inv_mass_, n);
  r.vec_n(dir_active_, m_.direction_constraints.size());
  if (!restore_report(r, last_, nb)) return bad("truncated");
  for (const auto& c : m_.forces) {
    if (!r.tag(c->name()) || !c->restore_state(r)) return bad("contributor '" + c->name() + "'");
  }
  if (!r.tag("integrator_end")) return bad("trailing section");
  return Ok{};
}

EnergyReport Integrator::energies() const {
  return last_;
}

Vec3 Integrator::reaction_force(std::size_t i) const {
  const auto& p = m_.prescribed.at(i);
  Vec3 s = Vec3::Zero();
  for (int k : p.nodes) {
    if (static_cast<std::size_t>(k) < r_prev_.size())
      s += p.axis.isZero() ? r_prev_[k] : Vec3(r_prev_[k].dot(p.axis) * p.axis);
  }
  return s;
}

}  // namespace colonsim
