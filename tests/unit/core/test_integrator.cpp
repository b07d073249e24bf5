// Explicit integrator: central-difference accuracy, constraints, reactions, damping, mass
// scaling, energy accounting, errors as values, thread independence.
#include <gtest/gtest.h>

#include <cmath>

#include "colonsim/integrator.hpp"
#include "colonsim/shell.hpp"

namespace colonsim {
namespace {

/// Linear springs from each node to its reference position, plus a constant load.
class Springs : public ForceContributor {
 public:
  Springs(double k, Vec3 load, double nan_after_t = 1e300)
      : k_(k), load_(load), nan_t_(nan_after_t) {}
  std::string name() const override { return "springs"; }
  ForceKind kind() const override { return ForceKind::kInternal; }
  int body() const override { return 0; }
  std::size_t num_items() const override { return n_; }
  Result<Ok> prepare(const StepContext& ctx) override {
    n_ = ctx.nodes->size();
    f_.resize(n_);
    w_.resize(n_);
    return Ok{};
  }
  void compute(const StepContext& ctx, std::size_t b, std::size_t e) override {
    for (std::size_t i = b; i < e; ++i) {
      const Vec3 u = ctx.nodes->x[i] - ctx.nodes->x0[i];
      f_[i] = -k_ * u;
      w_[i] = 0.5 * k_ * u.squaredNorm();
      if (ctx.t_s > nan_t_) f_[i].x() = std::nan("");
    }
  }
  Result<Ok> finish(const StepContext&) override {
    e_ = 0;
    for (double w : w_) e_ += w;
    return Ok{};
  }
  void gather(const StepContext& ctx, std::size_t b, std::size_t e,
              const ForceTarget& out) const override {
    for (std::size_t i = b; i < std::min(e, n_); ++i) {
      out.conservative[i] += f_[i];
      if (ctx.want_stiffness && out.stiffness) out.stiffness[i] += k_;
    }
  }
  double potential_energy() const override { return e_; }

 private:
  double k_;
  Vec3 load_;
  double nan_t_;
  std::size_t n_ = 0;
  std::vector<Vec3> f_;
  std::vector<double> w_;
  double e_ = 0;
};

/// Constant load on every node (kExternal).
class Load : public ForceContributor {
 public:
  explicit Load(Vec3 f) : f_(f) {}
  std::string name() const override { return "load"; }
  ForceKind kind() const override { return ForceKind::kExternal; }
  std::size_t num_items() const override { return 0; }
  void compute(const StepContext&, std::size_t, std::size_t) override {}
  void gather(const StepContext&, std::size_t b, std::size_t e,
              const ForceTarget& out) const override {
    for (std::size_t i = b; i < e; ++i) out.conservative[i] += f_;
  }

 private:
  Vec3 f_;
};

Model oscillator(double k, double m, int n = 1) {
  Model model;
  model.add_body("point");
  std::vector<Vec3> x(n, Vec3::Zero());
  model.add_nodes(0, x, std::vector<double>(n, m));
  model.forces.push_back(std::make_shared<Springs>(k, Vec3::Zero()));
  return model;
}

TEST(Integrator, HarmonicOscillatorMatchesCentralDifferenceFrequencyAndConservesEnergy) {
  const double k = 100.0, m = 1.0;
  Model model = oscillator(k, m);
  model.nodes.v[0] = Vec3(1.0, 0, 0);
  IntegratorSettings s;
  s.dt_safety = 0.1;
  Integrator it(model, s);
  ASSERT_TRUE(it.initialize().ok());
  const double dt = it.dt();
  EXPECT_NEAR(dt, 0.1 * 2.0 / std::sqrt(k / m), 1e-15);
  // Central difference: x_n = A sin(n Omega dt), cos(Omega dt) = 1 - (w dt)^2 / 2.
  const double w = std::sqrt(k / m), om = std::acos(1.0 - 0.5 * w * w * dt * dt) / dt;
  double max_err = 0;
  for (int i = 0; i < 2000; ++i) {
    ASSERT_TRUE(it.step().ok());
    max_err = std::max(max_err, it.energies().balance_error);
  }
  // v(1/2) = v0 + 0 => amplitude v0 dt / sin(Omega dt) (exact discrete solution).
  const double amp = 1.0 * dt / std::sin(om * dt);
  EXPECT_NEAR(model.nodes.x[0].x(), amp * std::sin(om * it.time()), 1e-9);
  EXPECT_LT(max_err, 1e-12);
}

TEST(Integrator, ConstantLoadWorkIsBookedAndStaticSolutionReachedWithDamping) {
  const double k = 50.0;
  Model model = oscillator(k, 2.0);
  model.forces.push_back(std::make_shared<Load>(Vec3(0, 3.0, 0)));
  IntegratorSettings s;
  s.damping_per_s = 2.0 * std::sqrt(k / 2.0);  // critical
  s.dt_max_s = 0.01;
  Integrator it(model, s);
  ASSERT_TRUE(it.advance_to(5.0).ok());
  EXPECT_NEAR(model.nodes.x[0].y(), 3.0 / k, 1e-8);
  const auto e = it.energies();
  EXPECT_NEAR(e.external_work_j, 3.0 * 3.0 / k, 1e-6);
  EXPECT_NEAR(e.internal_total(), 0.5 * 9.0 / k, 1e-6);
  EXPECT_NEAR(e.damping_j, 0.5 * 9.0 / k, 1e-4);  // the other half is dissipated
  EXPECT_LT(e.balance_error, 1e-3);
}

TEST(Integrator, DirectionConstraintHoldsOnlyInsideItsWindow) {
  Model model = oscillator(1e-6, 1.0);
  model.forces.push_back(std::make_shared<Load>(Vec3(1.0, 1.0, 0)));
  model.direction_constraints.push_back({"lateral", {0}, Vec3::UnitX(), 0.0, 0.5});
  IntegratorSettings s;
  s.dt_max_s = 1e-3;
  Integrator it(model, s);
  ASSERT_TRUE(it.advance_to(0.5).ok());
  EXPECT_EQ(model.nodes.x[0].x(), 0.0);
  EXPECT_GT(model.nodes.x[0].y(), 0.1);
  ASSERT_TRUE(it.advance_to(0.6).ok());
  EXPECT_GT(model.nodes.x[0].x(), 1e-3);
}

TEST(Integrator, PrescribedVelocityMovesNodesAndReportsTheReaction) {
  const double k = 40.0;
  Model model = oscillator(k, 1.0);
  model.prescribed.push_back(
      {"drive", {0}, [](double t) { return Vec3(t < 0.5 ? 0.2 : 0.0, 0, 0); }, Vec3::Zero()});
  IntegratorSettings s;
  s.dt_max_s = 1e-3;
  Integrator it(model, s);
  ASSERT_TRUE(it.advance_to(1.0).ok());
  EXPECT_NEAR(model.nodes.x[0].x(), 0.1, 1e-9);
  // Static: the driver holds the spring: reaction = k u.
  EXPECT_NEAR(it.reaction_force(0).x(), k * 0.1, 1e-9);
  // The driver's work is the stored spring energy.
  EXPECT_NEAR(it.energies().external_work_j, 0.5 * k * 0.01, 1e-6);
}

TEST(Integrator, MassScalingReachesTheTargetStepAndReportsAddedMass) {
  Model model = oscillator(1e4, 1.0, 3);
  IntegratorSettings s;
  s.mass_scaling_dt_s = 0.05;
  Integrator it(model, s);
  ASSERT_TRUE(it.initialize().ok());
  EXPECT_NEAR(it.dt(), 0.05, 1e-12);
  const double need = 1e4 * std::pow(0.05 / (2 * s.dt_safety), 2);
  EXPECT_NEAR(it.added_mass_kg(), 3 * (need - 1.0), 1e-9);
}

/// Hardening spring per node: W = c |u|^4 / 4, f = -c |u|^2 u, stiffness bound 3 c |u|^2.
class Quartic : public ForceContributor {
 public:
  explicit Quartic(double c) : c_(c) {}
  std::string name() const override { return "quartic"; }
  ForceKind kind() const override { return ForceKind::kInternal; }
  int body() const override { return 0; }
  std::size_t num_items() const override { return 0; }
  void compute(const StepContext&, std::size_t, std::size_t) override {}
  Result<Ok> finish(const StepContext& ctx) override {
    e_ = 0;
    for (std::size_t i = 0; i < ctx.nodes->size(); ++i)
      e_ += 0.25 * c_ * std::pow((ctx.nodes->x[i] - ctx.nodes->x0[i]).squaredNorm(), 2);
    return Ok{};
  }
  void gather(const StepContext& ctx, std::size_t b, std::size_t e,
              const ForceTarget& out) const override {
    for (std::size_t i = b; i < e; ++i) {
      const Vec3 u = ctx.nodes->x[i] - ctx.nodes->x0[i];
      out.conservative[i] -= c_ * u.squaredNorm() * u;
      if (ctx.want_stiffness && out.stiffness) out.stiffness[i] += 3 * c_ * u.squaredNorm();
    }
  }
  double potential_energy() const override { return e_; }

 private:
  double c_;
  double e_ = 0;
};

TEST(Integrator, MassAddedToAMovingNodeIsInTheEnergyBalance) {
  // A node launched at 1 m/s into a hardening spring: its stiffness (up to ~4e4 N/m) makes
  // mass scaling add mass while it still moves. Adding mass at an unchanged velocity would
  // create 1/2 dm v^2 (~10 % of the 0.5 J here); the balance must close with E_ms instead.
  Model model;
  model.add_body("point");
  model.add_nodes(0, {Vec3::Zero()}, {1.0});
  model.forces.push_back(std::make_shared<Quartic>(1e8));
  model.nodes.v[0] = Vec3(1.0, 0, 0);
  IntegratorSettings s;
  s.dt_safety = 0.1;
  s.dt_max_s = 1e-4;
  s.mass_scaling_dt_s = 1.2e-3;
  Integrator it(model, s);
  ASSERT_TRUE(it.advance_to(0.05).ok());
  const EnergyReport e = it.energies();
  EXPECT_GT(it.added_mass_kg(), 0.2);
  EXPECT_GT(e.mass_scaling_j, 0.02);
  EXPECT_LT(e.balance_error, 2e-3);
  // Before this accounting (v kept, nothing booked) the balance error here was 0.16.
}

TEST(Integrator, FailuresComeBackAsErrorValues) {
  {
    Model model = oscillator(1e30, 1e-12);
    Integrator it(model, IntegratorSettings{});
    auto r = it.initialize();
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, "dt_collapse");
  }
  {
    Model model;
    model.add_body("p");
    model.add_nodes(0, {Vec3::Zero()}, {1.0});
    model.forces.push_back(std::make_shared<Springs>(1.0, Vec3::Zero(), 0.05));
    IntegratorSettings s;
    s.dt_max_s = 0.01;
    Integrator it(model, s);
    auto r = it.advance_to(1.0);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, "nan");
  }
  {
    // A triangle squashed flat is an inversion.
    TriMesh m = make_plate_mesh(0.01, 0.01, 1, 1, PlatePattern::kStructured);
    Model model;
    ASSERT_TRUE(ShellBody::add_to(model, m, ShellParams{}).ok());
    model.nodes.x[3] = model.nodes.x[0];
    Integrator it(model, IntegratorSettings{});
    auto r = it.initialize();
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, "element_inversion");
  }
  {
    Model model;
    model.add_body("p");
    model.add_nodes(0, {Vec3::Zero()}, {0.0});
    Integrator it(model, IntegratorSettings{});
    EXPECT_EQ(it.initialize().error().code, "invalid_model");
  }
}

/// f = -alpha m v(n-1/2) on every node (explicit); reports alpha as its damping rate if `report`.
class ExplicitDamper : public ForceContributor {
 public:
  ExplicitDamper(double alpha, bool report) : alpha_(alpha), report_(report) {}
  std::string name() const override { return "damper"; }
  ForceKind kind() const override { return ForceKind::kExternal; }
  std::size_t num_items() const override { return 0; }
  void compute(const StepContext&, std::size_t, std::size_t) override {}
  void gather(const StepContext& ctx, std::size_t b, std::size_t e,
              const ForceTarget& out) const override {
    for (std::size_t i = b; i < e; ++i) {
      out.dissipative[i] -= alpha_ * ctx.nodes->mass[i] * ctx.nodes->v[i];
      if (report_ && ctx.want_stiffness && out.damping_rate) out.damping_rate[i] += alpha_;
    }
  }

 private:
  double alpha_;
  bool report_;
};

TEST(Integrator, ExplicitDamperEntersTheStableStep) {
  // k 1e4 N/m, m 1 kg (omega 100 rad/s), alpha 500 1/s: the stiffness alone allows dt = 0.018 s,
  // where alpha dt = 9 > 2 makes v grow 8x per step. With the damper in the step (BLM 2014
  // §6.2): dt = 0.9 x 2 / (sqrt(omega^2 + (alpha/2)^2) + alpha/2) = 3.5e-3 s, alpha dt = 1.77.
  const double k = 1e4, alpha = 500.0;
  Model model = oscillator(k, 1.0);
  model.forces.push_back(std::make_shared<ExplicitDamper>(alpha, true));
  model.nodes.v[0] = Vec3(1.0, 0, 0);
  IntegratorSettings s;
  Integrator it(model, s);
  ASSERT_TRUE(it.initialize().ok());
  const double a = 0.5 * alpha;
  EXPECT_NEAR(it.dt(), 2.0 * kDampedStepFraction / (std::sqrt(k + a * a) + a), 1e-15);
  ASSERT_TRUE(it.advance_to(0.5).ok());
  // Overdamped (zeta 2.5): the slow mode decays as exp(-t k/(m alpha)) = exp(-10) by 0.5 s.
  // (No balance check: the first half step from v0 with f0 = -alpha m v0 books an O(alpha dt)
  // start-up offset, as any start with a force does; docs/solver.md.)
  EXPECT_LT(model.nodes.x[0].norm(), 1e-4 * 1.0 / 100.0);
  EXPECT_LT(model.nodes.v[0].norm(), 1e-3);
}

TEST(Integrator, UnstableStepIsAnErrorValue) {
  // The same damper, not reporting its rate: dt = 0.018 s, alpha dt = 9; v flips and grows 8x
  // per step. It must end as Error{"unstable"} within a few steps, not as a number overflow.
  Model model = oscillator(1e4, 1.0);
  model.forces.push_back(std::make_shared<ExplicitDamper>(500.0, false));
  model.nodes.v[0] = Vec3(1.0, 0, 0);
  Integrator it(model, IntegratorSettings{});
  auto r = it.advance_to(1.0);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "unstable") << r.error().message;
  EXPECT_LT(it.steps(), 20);
}

TEST(Integrator, ExcessiveMassScalingIsAnErrorValue) {
  // Target 0.05 s on k 1e4 N/m: each 1 kg node needs 1e4 (0.05 / 1.8)^2 = 7.7 kg.
  Model model = oscillator(1e4, 1.0, 3);
  IntegratorSettings s;
  s.mass_scaling_dt_s = 0.05;
  s.max_added_mass_fraction = 5.0;
  {
    Integrator it(model, s);
    auto r = it.initialize();
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.error().code, "mass_scaling_excessive") << r.error().message;
  }
  model = oscillator(1e4, 1.0, 3);
  s.max_added_mass_fraction = 7.0;
  Integrator it(model, s);
  ASSERT_TRUE(it.initialize().ok());
  ASSERT_EQ(it.added_mass_by_body_kg().size(), 1u);
  EXPECT_NEAR(it.added_mass_by_body_kg()[0], it.added_mass_kg(), 1e-12);
  EXPECT_NEAR(it.body_mass_kg()[0], 3.0, 1e-15);
}

TEST(Integrator, OneAndTwoThreadsGiveBitIdenticalShellResults) {
  auto run = [](int threads) {
    TriMesh mesh = make_cylinder_mesh(0.025, 0.1, 24, 16);
    Model model;
    auto sb = ShellBody::add_to(model, mesh, ShellParams{}).value();
    std::vector<std::array<int, 3>> tri;
    for (const auto& e : sb->elements()) tri.push_back(e.n);
    model.forces.push_back(
        std::make_shared<PressureLoad>(tri, model.nodes.size(), [](double) { return 500.0; }));
    for (int i : mesh.node_sets.at("end0")) model.fixed_nodes.push_back(i);
    for (int i : mesh.node_sets.at("end1")) model.fixed_nodes.push_back(i);
    IntegratorSettings s;
    s.threads = threads;
    s.chunk = 64;
    Integrator it(model, s);
    EXPECT_TRUE(it.initialize().ok());
    for (int i = 0; i < 100; ++i) EXPECT_TRUE(it.step().ok());
    // The request is not a guarantee (OMP_THREAD_LIMIT, OMP_DYNAMIC): the runtime's team size.
    EXPECT_EQ(it.threads_used(), threads);
    return std::make_pair(model.nodes.x, it.energies().internal_total());
  };
  const auto a = run(1), b = run(2);
  ASSERT_EQ(a.first.size(), b.first.size());
  for (std::size_t i = 0; i < a.first.size(); ++i)
    for (int d = 0; d < 3; ++d) ASSERT_EQ(a.first[i][d], b.first[i][d]) << i;
  EXPECT_EQ(a.second, b.second);
  EXPECT_GT(a.second, 0.0);
}

}  // namespace
}  // namespace colonsim
