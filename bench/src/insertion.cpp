// Insertion benchmark: where the time of one coarse study run goes (SDC, β = 45°), measured by
// wrapping every force contributor of the scene in wall-clock counters, and what sets the step.
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>

#include "colonsim/bench.hpp"
#include "colonsim/integrator.hpp"
#include "colonsim/scenario.hpp"

namespace colonsim::bench {

namespace {

using Clock = std::chrono::steady_clock;

/// Forwards every call to `inner` and adds the wall time of prepare/compute/finish/gather.
class Timed : public ForceContributor {
 public:
  explicit Timed(std::shared_ptr<ForceContributor> inner) : in_(std::move(inner)) {}
  [[nodiscard]] std::string name() const override { return in_->name(); }
  [[nodiscard]] ForceKind kind() const override { return in_->kind(); }
  [[nodiscard]] int body() const override { return in_->body(); }
  Result<Ok> prepare(const StepContext& ctx) override {
    const auto t0 = Clock::now();
    auto r = in_->prepare(ctx);
    prepare_s += secs(t0);
    return r;
  }
  [[nodiscard]] std::size_t num_items() const override { return in_->num_items(); }
  void compute(const StepContext& ctx, std::size_t b, std::size_t e) override {
    const auto t0 = Clock::now();
    in_->compute(ctx, b, e);
    compute_s += secs(t0);
  }
  [[nodiscard]] int num_phases() const override { return in_->num_phases(); }
  [[nodiscard]] std::size_t phase_items(int p) const override { return in_->phase_items(p); }
  void compute_phase(const StepContext& ctx, int p, std::size_t b, std::size_t e) override {
    const auto t0 = Clock::now();
    in_->compute_phase(ctx, p, b, e);
    compute_s += secs(t0);
  }
  Result<Ok> finish(const StepContext& ctx) override {
    const auto t0 = Clock::now();
    auto r = in_->finish(ctx);
    finish_s += secs(t0);
    return r;
  }
  void gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override {
    const auto t0 = Clock::now();
    in_->gather(ctx, n0, n1, out);
    gather_s += secs(t0);
  }
  [[nodiscard]] double potential_energy() const override { return in_->potential_energy(); }

  double prepare_s = 0, compute_s = 0, finish_s = 0;
  mutable double gather_s = 0;

 private:
  static double secs(Clock::time_point t0) {
    return std::chrono::duration<double>(Clock::now() - t0).count();
  }
  std::shared_ptr<ForceContributor> in_;
};

}  // namespace

void run_insertion_bench(const BenchOptions& opt, nlohmann::json& out) {
  JobSpec js;
  js.scope.name = "SDC";
  js.scope.diameter_m = 13.3e-3;
  js.beta_rad = 45.0 * std::numbers::pi / 180.0;
  js.mesh.preset = "coarse";
  js.mesh.element_size_m = 8e-3;
  js.motion = scenario::default_motion();
  // s; kept at the pre-session-5 default end (1.2 s) so the figure compares across sessions.
  js.end_time_s = opt.quick ? 0.05 : 1.2;
  auto built = scenario::build_scene(js, js.numerics);
  nlohmann::json& o = out["insertion_coarse_sdc45"];
  if (!built) {
    o["error"] = built.error().message;
    out["insertion_ok"] = false;
    return;
  }
  scenario::Scene& sc = *built.value();
  std::vector<std::shared_ptr<Timed>> timed;
  for (auto& f : sc.model.forces) {
    timed.push_back(std::make_shared<Timed>(f));
    f = timed.back();
  }
  IntegratorSettings is;
  is.dt_safety = js.numerics.dt_safety;
  is.mass_scaling_dt_s = js.numerics.mass_scaling_dt_s;
  Integrator integ(sc.model, is);
  const auto t0 = Clock::now();
  auto r = integ.initialize();
  double dt_min = integ.dt(), dt_sum = 0.0;
  long long contact_free_steps = 0;
  while (r && integ.time() < js.end_time_s) {
    r = integ.step();
    dt_min = std::min(dt_min, integ.dt());
    dt_sum += integ.dt();
    if (sc.contact->active_pairs() == 0) ++contact_free_steps;
    if (opt.log && integ.steps() % 10000 == 0)
      opt.log("insertion: t = " + std::to_string(integ.time()) + " s");
  }
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
  if (!r) o["error"] = r.error().message;
  o["end_time_s"] = js.end_time_s;
  o["steps"] = integ.steps();
  o["wall_s"] = wall;
  o["us_per_step"] = 1e6 * wall / std::max<long long>(1, integ.steps());
  o["dt_min_s"] = dt_min;
  o["dt_mean_s"] = integ.steps() > 0 ? dt_sum / static_cast<double>(integ.steps()) : 0.0;
  o["steps_without_contact"] = contact_free_steps;
  o["added_mass_kg"] = integ.added_mass_kg();
  o["contact_pair_rebuilds"] = sc.contact->rebuilds();
  double accounted = 0.0;
  for (const auto& t : timed) {
    const double s = t->prepare_s + t->compute_s + t->finish_s + t->gather_s;
    accounted += s;
    o["contributors"][t->name()] = {{"prepare_s", t->prepare_s},
                                    {"compute_s", t->compute_s},
                                    {"finish_s", t->finish_s},
                                    {"gather_s", t->gather_s},
                                    {"total_s", s}};
  }
  o["integrator_and_other_s"] = wall - accounted;
  // No speed target here (the Table I module has one); a failed build or run fails the bench.
  out["insertion_ok"] = r.ok();
}

}  // namespace colonsim::bench
