// Contact kernels: closest points, penalty gradient against finite differences, damping and
// friction signs, and the hashed broad phase against brute force.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "colonsim/contact.hpp"
#include "colonsim/geometry.hpp"
#include "colonsim/integrator.hpp"

using namespace colonsim;
using namespace colonsim::contact;
using Eigen::Vector3d;

TEST(ClosestPoints, PointAboveTriangleInteriorProjects) {
  const Vector3d w = closest_point_triangle({0.2, 0.2, 1.0}, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  EXPECT_NEAR(w[0], 0.6, 1e-14);
  EXPECT_NEAR(w[1], 0.2, 1e-14);
  EXPECT_NEAR(w[2], 0.2, 1e-14);
}

TEST(ClosestPoints, SegmentTriangleMatchesDenseSampling) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Vector3d y0(0, 0, 0), y1(1, 0, 0), y2(0.3, 0.9, 0);
    Vector3d a0(u(rng), u(rng), 0.2 + std::abs(u(rng))), a1(u(rng), u(rng), 0.2 + std::abs(u(rng)));
    const Closest c = closest_segment_triangle(a0, a1, y0, y1, y2);
    double best = 1e9;
    for (int i = 0; i <= 400; ++i) {
      const Vector3d p = a0 + (a1 - a0) * (i / 400.0);
      const Vector3d w = closest_point_triangle(p, y0, y1, y2);
      best = std::min(best, (p - (w[0] * y0 + w[1] * y1 + w[2] * y2)).norm());
    }
    EXPECT_LE(c.distance, best + 1e-12);
    EXPECT_GT(c.distance, best - 1e-4);
  }
}

namespace {
double fd(const std::function<double()>& e, double& x, double h) {
  const double x0 = x;
  x = x0 + h;
  const double ep = e();
  x = x0 - h;
  const double em = e();
  x = x0;
  return (ep - em) / (2 * h);
}
}  // namespace

TEST(PenaltyPair, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int checked = 0;
  for (int trial = 0; trial < 80; ++trial) {
    const double hard = trial % 2 == 0 ? 0.0 : 5e-4;  // linear and hardening penalty, m
    std::array<Vector3d, 3> y = {Vector3d(0, 0, 0), Vector3d(0.01, 0, 0),
                                 Vector3d(0.004, 0.009, 0)};
    std::array<Vector3d, 2> a = {
        Vector3d(0.004 + 0.004 * u(rng), 0.003 + 0.004 * u(rng), 0.004 + 0.001 * u(rng)),
        Vector3d(0.006 + 0.004 * u(rng), 0.004 + 0.004 * u(rng), 0.004 + 0.001 * u(rng))};
    const double off = 0.0056, k = 2e4;
    std::array<Vector3d, 2> ga;
    std::array<Vector3d, 3> gy;
    const double e0 = pair_energy(a, y, off, k, &ga, &gy, hard);
    if (e0 <= 0.0) continue;
    ++checked;
    auto e = [&] { return pair_energy(a, y, off, k, nullptr, nullptr, hard); };
    for (int i = 0; i < 2; ++i)
      for (int d = 0; d < 3; ++d)
        EXPECT_NEAR(fd(e, a[i][d], 1e-9), ga[i][d], 1e-5 * (ga[i].norm() + 1e-6));
    for (int i = 0; i < 3; ++i)
      for (int d = 0; d < 3; ++d)
        EXPECT_NEAR(fd(e, y[i][d], 1e-9), gy[i][d], 1e-5 * (gy[i].norm() + 1e-6));
  }
  EXPECT_GT(checked, 20);
}

TEST(PenaltyPair, HardeningForceAndTangentAreDerivativesOfItsEnergy) {
  // U = k (δ²/2 + δ⁴/(4 δ_h²)): f = dU/dδ and k_t = df/dδ by central differences.
  const double k = 3e4, dh = 1e-4;
  for (double d : {2e-5, 1e-4, 3e-4}) {
    const Penalty p = penalty(d, k, dh);
    const double h = 1e-8;
    const double fd_f = (penalty(d + h, k, dh).energy_j - penalty(d - h, k, dh).energy_j) / (2 * h);
    const double fd_k = (penalty(d + h, k, dh).force_n - penalty(d - h, k, dh).force_n) / (2 * h);
    EXPECT_NEAR(p.force_n, fd_f, 1e-6 * p.force_n);
    EXPECT_NEAR(p.tangent_n_m, fd_k, 1e-6 * p.tangent_n_m);
  }
  // k at contact onset, the linear limit, and 1 + 3 = 4 k at δ = δ_h.
  EXPECT_DOUBLE_EQ(penalty(0.0, k, dh).tangent_n_m, k);
  EXPECT_DOUBLE_EQ(penalty(2e-4, k, 0.0).force_n, k * 2e-4);
  EXPECT_DOUBLE_EQ(penalty(dh, k, dh).tangent_n_m, 4.0 * k);
}

TEST(PenaltyPair, ConservativeForcesAreMinusGradientAndDampingOpposesApproach) {
  std::array<Vector3d, 5> x = {Vector3d(0.003, 0.002, 0.005), Vector3d(0.007, 0.003, 0.005),
                               Vector3d(0, 0, 0), Vector3d(0.01, 0, 0), Vector3d(0.004, 0.009, 0)};
  std::array<Vector3d, 5> v;
  for (auto& vi : v) vi.setZero();
  v[0] = v[1] = Vector3d(0.1, 0, -0.05);  // approaching and sliding along +x
  Params p;
  p.offset_m = 0.0056;
  p.stiffness_n_m = 2e4;
  p.damping_ratio = 0.3;
  p.friction = 0.2;
  p.friction_law = FrictionLaw::kRegularized;  // a velocity law: no slip history here
  p.hardening_depth_m = 2e-4;
  const std::array<double, 5> m = {2e-3, 2e-3, 1e-4, 1e-4, 1e-4};
  const PairForces pf = pair_forces(x, v, m, p);
  ASSERT_LT(pf.gap_m, 0.0);
  std::array<Vector3d, 2> ga;
  std::array<Vector3d, 3> gy;
  pair_energy({x[0], x[1]}, {x[2], x[3], x[4]}, p.offset_m, p.stiffness_n_m, &ga, &gy,
              p.hardening_depth_m);
  EXPECT_DOUBLE_EQ(pf.tangent_n_m,
                   penalty(-pf.gap_m, p.stiffness_n_m, p.hardening_depth_m).tangent_n_m);
  EXPECT_LT((pf.fc[0] + ga[0]).norm(), 1e-12);
  EXPECT_LT((pf.fc[4] + gy[2]).norm(), 1e-12);
  // Dissipative forces do negative work on the relative motion and sum to zero.
  double power = 0.0;
  Vector3d sum = Vector3d::Zero();
  for (int i = 0; i < 5; ++i) {
    power += pf.fd[i].dot(v[i]);
    sum += pf.fd[i];
  }
  EXPECT_LT(power, 0.0);
  EXPECT_LT(sum.norm(), 1e-12);
  // Friction opposes the sliding direction (+x) on the rod.
  EXPECT_LT(pf.fd[0].x() + pf.fd[1].x(), 0.0);
}

TEST(BroadPhase, SpatialHashFindsExactlyTheBruteForcePairs) {
  ColonSpec c;
  auto cm = geometry::build_colon_mesh(c, 0.5, 8e-3).value();
  // A wiggly rod inside the tube: along the centre line, offset towards the wall.
  std::vector<Vector3d> x;
  const int nr = 60;
  for (int i = 0; i < nr; ++i) {
    const double s = cm.centerline.length() * i / (nr - 1.0);
    x.push_back(cm.centerline.point(s) + Vector3d(0, 0, 0.018 * std::sin(7.0 * s)));
  }
  const int n_rod = nr;
  for (const auto& p : cm.mesh.x) x.push_back(p);
  Params p;
  p.offset_m = 0.0066 + 0.001;
  RodWallContact contact(0, n_rod, n_rod, cm.mesh.tri, static_cast<int>(cm.mesh.x.size()), p);
  const auto h = contact.hashed_pairs(x), b = contact.brute_force_pairs(x);
  EXPECT_FALSE(b.empty());
  EXPECT_EQ(h, b);
}

TEST(StableStep, PairStiffnessGoesToNodesByClosestPointWeights) {
  // Gershgorin row sum of k (w wᵀ) at node i is k |w_i| Σ|w_j| = 2 k |w_i| (Σ|w| = 2: segment
  // weights sum to 1, triangle weights to 1). A vertical segment beside vertex 0 of a triangle:
  // the closest points are segment end 0 and vertex 0, so w_rod = (1, 0), w_tri = (1, 0, 0).
  std::vector<Vec3> x = {Vec3(-0.001, -0.001, 0.005), Vec3(-0.001, -0.001, 0.015), Vec3(0, 0, 0),
                         Vec3(0.01, 0, 0), Vec3(0, 0.01, 0)};
  NodeArrays nd;
  nd.x0 = nd.x = x;
  nd.v.assign(5, Vec3::Zero());
  nd.mass.assign(5, 1e-3);
  nd.body = {0, 0, 1, 1, 1};
  Params p;
  p.stiffness_n_m = 1e4;
  p.offset_m = 0.006;
  RodWallContact c(0, 2, 2, {{0, 1, 2}}, 3, p);
  StepContext ctx;
  ctx.nodes = &nd;
  ctx.want_stiffness = true;
  ASSERT_TRUE(c.prepare(ctx).ok());
  ASSERT_EQ(c.num_items(), 1u);
  c.compute(ctx, 0, 1);
  ASSERT_TRUE(c.finish(ctx).ok());
  EXPECT_GT(c.max_penetration_m(), 0.0);
  std::vector<Vec3> fc(5, Vec3::Zero()), fd(5, Vec3::Zero());
  std::vector<double> k(5, 0.0);
  ForceTarget out{fc.data(), fd.data(), k.data()};
  c.gather(ctx, 0, 5, out);
  EXPECT_DOUBLE_EQ(k[0], 2.0 * p.stiffness_n_m);
  EXPECT_DOUBLE_EQ(k[1], 0.0);
  EXPECT_DOUBLE_EQ(k[2], 2.0 * p.stiffness_n_m);
  EXPECT_DOUBLE_EQ(k[3], 0.0);
  EXPECT_DOUBLE_EQ(k[4], 0.0);
  // With a hardening penalty the bound uses the tangent k (1 + 3 δ²/δ_h²).
  p.hardening_depth_m = 5e-4;
  RodWallContact ch(0, 2, 2, {{0, 1, 2}}, 3, p);
  ASSERT_TRUE(ch.prepare(ctx).ok());
  ch.compute(ctx, 0, 1);
  ASSERT_TRUE(ch.finish(ctx).ok());
  std::fill(k.begin(), k.end(), 0.0);
  ch.gather(ctx, 0, 5, out);
  const double kt = penalty(ch.max_penetration_m(), p.stiffness_n_m, 5e-4).tangent_n_m;
  EXPECT_GT(kt, 1.5 * p.stiffness_n_m);
  EXPECT_DOUBLE_EQ(k[0], 2.0 * kt);
  EXPECT_DOUBLE_EQ(k[2], 2.0 * kt);
}

TEST(StableStep, NearPairsBoundTheStepFromAGapOfATenthOfTheSkinOnly) {
  // A pair counts in the step from g < 0.1 margin (RodWallContact::compute); pairs whose boxes
  // are farther apart skip the closest points. A vertical segment above the interior of a
  // triangle (distance = box distance = its height z0): at g = 0.1 margin -+ 1 µm the node
  // stiffness is 2 k |w_i| (w_rod = (1, 0), triangle weights of the foot point) resp. 0, and
  // neither has a force or energy.
  Params p;
  p.stiffness_n_m = 1e4;
  p.offset_m = 0.006;
  p.margin_m = 3e-3;
  for (const double dz : {-1e-6, 1e-6}) {
    const double z0 = p.offset_m + 0.1 * p.margin_m + dz;
    std::vector<Vec3> x = {Vec3(0.002, 0.003, z0), Vec3(0.002, 0.003, z0 + 0.01), Vec3(0, 0, 0),
                           Vec3(0.01, 0, 0), Vec3(0, 0.01, 0)};
    NodeArrays nd;
    nd.x0 = nd.x = x;
    nd.v.assign(5, Vec3::Zero());
    nd.mass.assign(5, 1e-3);
    nd.body = {0, 0, 1, 1, 1};
    RodWallContact c(0, 2, 2, {{0, 1, 2}}, 3, p);
    StepContext ctx;
    ctx.nodes = &nd;
    ctx.want_stiffness = true;
    ASSERT_TRUE(c.prepare(ctx).ok());
    ASSERT_EQ(c.num_items(), 1u);  // within the skin: a candidate pair
    c.compute(ctx, 0, 1);
    ASSERT_TRUE(c.finish(ctx).ok());
    EXPECT_EQ(c.max_penetration_m(), 0.0);
    EXPECT_EQ(c.potential_energy(), 0.0);
    std::vector<Vec3> fc(5, Vec3::Zero()), fd(5, Vec3::Zero());
    std::vector<double> k(5, 0.0);
    ForceTarget out{fc.data(), fd.data(), k.data()};
    c.gather(ctx, 0, 5, out);
    for (int i = 0; i < 5; ++i) {
      EXPECT_EQ(fc[i].norm(), 0.0);
      EXPECT_EQ(fd[i].norm(), 0.0);
    }
    // Foot point (0.002, 0.003, 0): barycentric (0.5, 0.2, 0.3).
    const double kk = dz < 0.0 ? 2.0 * p.stiffness_n_m : 0.0;
    EXPECT_DOUBLE_EQ(k[0], kk) << dz;
    EXPECT_DOUBLE_EQ(k[1], 0.0) << dz;
    EXPECT_NEAR(k[2], 0.5 * kk, 1e-9 * p.stiffness_n_m) << dz;
    EXPECT_NEAR(k[3], 0.2 * kk, 1e-9 * p.stiffness_n_m) << dz;
    EXPECT_NEAR(k[4], 0.3 * kk, 1e-9 * p.stiffness_n_m) << dz;
  }
}

TEST(RodWallContact, AssembledForcesAreMinusTheGradientOfItsPotentialEnergy) {
  // A bowed rod (7 nodes, 5 mm segments) pressed into a wavy wall patch (6 x 4 structured cells,
  // 10 mm), several pairs active: face interiors, the sag point inside a segment, and the
  // feature deduplication of pairs sharing a vertex or edge. Hardening penalty, no damping or
  // friction: the gathered conservative forces must be -dU/dx of potential_energy().
  const int nr = 7, nx = 6, ny = 4;
  std::vector<Vec3> x;
  for (int i = 0; i < nr; ++i) {
    const double s = 0.005 * i;
    x.emplace_back(0.012 + s, 0.013 + 0.2 * s, 0.0073 + 10.0 * (s - 0.016) * (s - 0.016));
  }
  std::vector<std::array<int, 3>> tri;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      x.emplace_back(0.01 * i, 0.01 * j, 3e-4 * std::sin(90.0 * i * 0.01 + 40.0 * j * 0.01));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      tri.push_back({a, b, d});
      tri.push_back({a, d, c});
    }
  const int nw = (nx + 1) * (ny + 1), n = nr + nw;
  NodeArrays nd;
  nd.x0 = nd.x = x;
  nd.v.assign(n, Vec3::Zero());
  nd.mass.assign(n, 1e-3);
  nd.body.assign(n, 0);
  Params p;
  p.stiffness_n_m = 2e4;
  p.hardening_depth_m = 2e-4;
  p.offset_m = 0.0066 + 0.001;
  RodWallContact c(0, nr, nr, tri, nw, p);
  StepContext ctx;
  ctx.nodes = &nd;
  auto energy = [&](std::vector<Vec3>* f) {
    EXPECT_TRUE(c.prepare(ctx).ok());
    c.compute(ctx, 0, c.num_items());
    EXPECT_TRUE(c.finish(ctx).ok());
    if (f != nullptr) {
      f->assign(n, Vec3::Zero());
      std::vector<Vec3> fd(n, Vec3::Zero());
      c.gather(ctx, 0, n, ForceTarget{f->data(), fd.data(), nullptr});
      for (const auto& v : fd) EXPECT_EQ(v.norm(), 0.0);  // no damping, no friction
    }
    return c.potential_energy();
  };
  std::vector<Vec3> f;
  const double u = energy(&f);
  ASSERT_GT(u, 0.0);
  ASSERT_GE(c.active_pairs(), 3);
  double fmax = 0.0;
  for (const auto& v : f) fmax = std::max(fmax, v.norm());
  const double h = 1e-9;  // m
  int checked = 0;
  for (int i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d) {
      const double x0 = nd.x[i][d];
      nd.x[i][d] = x0 + h;
      const double up = energy(nullptr);
      nd.x[i][d] = x0 - h;
      const double um = energy(nullptr);
      nd.x[i][d] = x0;
      EXPECT_NEAR(f[i][d], -(up - um) / (2 * h), 1e-6 * fmax) << "node " << i << " dir " << d;
      if (f[i].norm() > 0.0) ++checked;
    }
  }
  EXPECT_GE(checked, 3 * 6);  // at least 6 nodes carry contact forces
  // Newton's third law: the forces sum to zero.
  Vec3 sum = Vec3::Zero();
  for (const auto& v : f) sum += v;
  EXPECT_LT(sum.norm(), 1e-12 * fmax);
}

namespace {

/// Dead load on one node (kExternal).
class NodeLoad : public ForceContributor {
 public:
  NodeLoad(int node, Vec3 f) : node_(node), f_(f) {}
  std::string name() const override { return "load"; }
  ForceKind kind() const override { return ForceKind::kExternal; }
  std::size_t num_items() const override { return 0; }
  void compute(const StepContext&, std::size_t, std::size_t) override {}
  void gather(const StepContext&, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override {
    if (static_cast<std::size_t>(node_) >= n0 && static_cast<std::size_t>(node_) < n1)
      out.conservative[node_] += f_;
  }

 private:
  int node_;
  Vec3 f_;
};

/// One contact pair: rod node 0 (mass m0, free) over the interior of a fixed wall triangle,
/// rod node 1 fixed 10 mm above it, the triangle's nodes fixed and heavy (1 kg: m_eff ~ m0).
/// A dead load F presses node 0 in; the static penetration is F / k (linear penalty).
struct OnePair {
  Model m;
  std::shared_ptr<RodWallContact> contact;
  double k = 0.0, m0 = 0.0, load = 0.0, offset = 0.006;
};

std::unique_ptr<OnePair> one_pair(Params p, double m0, double load, double start_depth,
                                  Vec3 v0 = Vec3::Zero()) {
  auto b = std::make_unique<OnePair>();
  b->k = p.stiffness_n_m;
  b->m0 = m0;
  b->load = load;
  p.offset_m = b->offset;
  const int rod = b->m.add_body("rod"), wall = b->m.add_body("wall");
  b->m.add_nodes(rod, {Vec3(0.003, 0.003, b->offset - start_depth), Vec3(0.003, 0.003, 0.016)},
                 {m0, m0});
  b->m.add_nodes(wall, {Vec3(0, 0, 0), Vec3(0.01, 0, 0), Vec3(0, 0.01, 0)}, {1.0, 1.0, 1.0});
  b->m.nodes.v[0] = v0;
  b->m.fixed_nodes = {1, 2, 3, 4};
  b->contact =
      std::make_shared<RodWallContact>(0, 2, 2, std::vector<std::array<int, 3>>{{0, 1, 2}}, 3, p);
  b->m.forces.push_back(b->contact);
  b->m.forces.push_back(std::make_shared<NodeLoad>(0, Vec3(0, 0, -load)));
  return b;
}

}  // namespace

TEST(StableStep, ContactDashpotAtTheWorstAllowedRatioAndSafetyStaysBounded) {
  // ζ = 1 with dt_safety 1.0 (the largest the API allows): the Gershgorin step takes
  // ω dt = sqrt(2) (ω² = k / m0), beyond the damped limit ω dt ≤ 2 (sqrt(1 + ζ²) − ζ) = 0.83 of
  // an explicit dashpot (Belytschko, Liu & Moran 2014, §6.2). Before, the node was thrown off
  // the wall (f_n ≥ 0: the dashpot only pushes) and flew away from it against the load. With
  // the pair's damped limit in the step it settles at the static depth F / k.
  Params p;
  p.stiffness_n_m = 1e4;  // N/m
  p.damping_ratio = 1.0;
  const double m0 = 1e-3, load = 1.0;  // kg, N: static depth 0.1 mm
  auto b = one_pair(p, m0, load, 0.5 * load / p.stiffness_n_m);
  IntegratorSettings is;
  is.dt_safety = 1.0;
  is.dt_max_s = 1e-3;  // s, a step once the node has no contact (all other nodes are fixed)
  Integrator integ(b->m, is);
  ASSERT_TRUE(integ.initialize().ok());
  // The pair's own limit (m_eff = m0 · 1 kg / (m0 + 1 kg), the wall rigid).
  const double meff = m0 * 1.0 / (m0 + 1.0);
  const double c = 2.0 * p.damping_ratio * std::sqrt(p.stiffness_n_m * meff);
  const double w = std::sqrt(p.stiffness_n_m / m0), a = 0.5 * c / m0;
  EXPECT_NEAR(integ.dt(), kDampedStepFraction * 2.0 / (a + std::sqrt(a * a + w * w)),
              1e-12 * integ.dt());
  const double z_eq = b->offset - load / p.stiffness_n_m;
  double dev_max = 0.0, dev_late = 0.0;
  for (int s = 0; s < 4000; ++s) {
    const auto r = integ.step();
    ASSERT_TRUE(r.ok()) << s << " " << r.error().code << ": " << r.error().message;
    const double dev = std::abs(b->m.nodes.x[0].z() - z_eq);
    dev_max = std::max(dev_max, dev);
    if (s >= 3000) dev_late = std::max(dev_late, dev);
  }
  // Started 0.05 mm from equilibrium: never further than that, and settled.
  EXPECT_LE(dev_max, 0.5 * load / p.stiffness_n_m * (1.0 + 1e-9));
  EXPECT_LT(dev_late, 1e-9);
}

TEST(StableStep, RegularisedFrictionDoesNotChatterAtTheStiffnessStep) {
  // A node sliding at 10 mm/s on a fixed wall, pressed by 1 N, no tangential load, μ 0.3: Coulomb
  // friction stops it and it stays at rest (reference: v_t = 0). At the stiffness step
  // (dt = 0.9 · 2 sqrt(m / 2k) = 2.0e-4 s) the regularised law's slope μ N / ε (ε 1 mm/s) is
  // 60 x its explicit limit 2 m / dt: before, v_t flipped sign every step with an amplitude of
  // up to dt μ N / m = 0.06 m/s, six times the initial speed. Now ε is raised to dt μ N / m.
  Params p;
  p.stiffness_n_m = 1e4;
  p.damping_ratio = 0.0;
  p.friction = 0.3;
  p.friction_law = FrictionLaw::kRegularized;
  const double m0 = 1e-3, v0 = 0.01;  // kg, m/s
  auto b = one_pair(p, m0, 1.0, 1e-4, Vec3(v0, 0, 0));
  Integrator integ(b->m, IntegratorSettings{});
  ASSERT_TRUE(integ.initialize().ok());
  EXPECT_GT(integ.dt() * p.friction * 1.0 / m0, 2.0 * 10.0 * p.slip_velocity_m_s);
  double v_late = 0.0;
  int flips = 0;
  double prev = v0;
  for (int s = 0; s < 2000; ++s) {
    const auto r = integ.step();
    ASSERT_TRUE(r.ok()) << s << " " << r.error().code << ": " << r.error().message;
    const double vx = b->m.nodes.v[0].x();
    if (s >= 1000) {
      v_late = std::max(v_late, std::abs(vx));
      if (vx * prev < 0.0) ++flips;
    }
    prev = vx;
  }
  EXPECT_LT(v_late, 1e-3 * v0);
  EXPECT_EQ(flips, 0);
}
