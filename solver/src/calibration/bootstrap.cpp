// AR(1)-sieve residual bootstrap of the selected fit: percentile intervals of its parameters
// and the 95 % prediction band (docs/calibration.md §2, "Bootstrap").
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

#include "calibration/internal.hpp"

namespace colonsim::calibration {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kZ95 = 1.959963984540054;  // two-sided 95 % normal quantile
// Work limit: replicates × points × internal coordinates. he2019 uniaxial + equibiaxial (120
// points, 3 coordinates) keeps its 200 replicates; the six VHB tests (2896 points, 7) get 197.
constexpr double kMaxWork = 4e6;
constexpr int kMinResamples = 50;  // the cap never goes below this
// A refit starts from the best fit, a Gauss–Newton step or a few away: 50 iterations are ample
// (the full fit allows 200 from its initial guess).
constexpr int kRefitIterations = 50;
// |ρ| of the sieve: at 0.99 the AR(1) correlation time is 199 points, already longer than most
// tests.
constexpr double kMaxRho = 0.99;

/// Type-7 quantile (linear between order statistics) of sorted `v`.
double quantile(const std::vector<double>& v, double q) {
  if (v.empty()) return kNaN;
  const double h = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<size_t>(std::floor(h));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (h - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

/// Index in [0, n) from a 64-bit draw (the standard fixes mt19937_64's output, not the
/// distributions', so this is the same on every platform; the modulo bias is below n / 2^64).
size_t draw(std::mt19937_64& rng, size_t n) {
  return static_cast<size_t>(rng() % n);
}

}  // namespace

namespace detail {

Result<Bootstrap> bootstrap(const Space& space, const std::vector<TestData>& tests,
                            const Options& o, const std::vector<double>& x, Fit& fit,
                            const CancelFn& cancel) {
  Bootstrap b;
  b.fit = fit.effect;
  b.requested_resamples = std::max(0, o.bootstrap_resamples);
  b.seed = o.bootstrap_seed;
  b.max_iterations = kRefitIterations;
  const int nx = static_cast<int>(space.xname.size());
  int n = 0;
  for (const auto& t : tests) n += static_cast<int>(t.stretch.size());
  b.resamples = b.requested_resamples;
  const double work = static_cast<double>(n) * std::max(1, nx);
  if (b.resamples * work > kMaxWork) {
    b.resamples = std::max(std::min(b.resamples, kMinResamples), static_cast<int>(kMaxWork / work));
  }
  // Residual e = measured − fitted, per test; ρ its pooled within-test lag-1 autocorrelation.
  std::vector<std::vector<double>> e(tests.size());
  double num = 0, den = 0;
  for (size_t t = 0; t < tests.size(); ++t) {
    for (size_t i = 0; i < tests[t].stress_pa.size(); ++i) {
      e[t].push_back(tests[t].stress_pa[i] - fit.model_pa[t][i]);
    }
    for (size_t i = 0; i < e[t].size(); ++i) {
      den += e[t][i] * e[t][i];
      if (i + 1 < e[t].size()) num += e[t][i] * e[t][i + 1];
    }
  }
  const double sse = den;
  // The lag-1 estimate of an AR(1) series of m points with an estimated mean is biased low by
  // about (1 + 3ρ)/m (Kendall 1954; the fit's own parameters take out more): corrected with m
  // the mean test length (ρ 0.7, 60 points: 0.65 -> 0.70).
  const double m_len = static_cast<double>(n) / static_cast<double>(tests.size());
  const double rho_hat = den > 0 ? num / den : 0.0;
  const double rho = std::clamp(rho_hat + (1.0 + 3.0 * rho_hat) / m_len, -kMaxRho, kMaxRho);
  b.ar1_coefficient = rho;
  b.noise_sd_pa = std::sqrt(sse / std::max(1, n - nx));
  // Innovations u_i = e_i − ρ e_{i−1} (from the second point of each test), centred, scaled by
  // sqrt(n/(n − k)) for the degrees of freedom the fit took out of the residual.
  std::vector<double> u;
  for (const auto& et : e) {
    for (size_t i = 1; i < et.size(); ++i) u.push_back(et[i] - rho * et[i - 1]);
  }
  if (u.empty() || b.resamples == 0) {
    b.resamples = 0;
    return b;
  }
  double mean = 0;
  for (double v : u) mean += v;
  mean /= static_cast<double>(u.size());
  const double dof = std::sqrt(static_cast<double>(n) / std::max(1, n - nx));
  double var_u = 0;
  for (double& v : u) {
    v = (v - mean) * dof;
    var_u += v * v;
  }
  var_u /= static_cast<double>(u.size());
  // The noise of a new point: the marginal s.d. of the sieve's process, var_u / (1 − ρ²), and
  // not below the fit's sqrt(SSE/(n − k)) (a fit to correlated noise absorbs part of it).
  b.noise_sd_pa = std::max(b.noise_sd_pa, std::sqrt(var_u / (1.0 - rho * rho)));
  // Burn-in: ρ^burn ≤ 1e-4, so a replicate's first point has the stationary variance.
  const int burn = std::abs(rho) > 1e-3
                       ? static_cast<int>(std::ceil(std::log(1e-4) / std::log(std::abs(rho))))
                       : 0;

  const int np = static_cast<int>(fit.params.size());
  std::vector<std::vector<double>> samples(np);
  // Welford accumulators of the refits' fitted stress, per test and point.
  std::vector<std::vector<double>> mean_pa(tests.size()), m2_pa(tests.size());
  for (size_t t = 0; t < tests.size(); ++t) {
    mean_pa[t].assign(tests[t].stress_pa.size(), 0.0);
    m2_pa[t].assign(tests[t].stress_pa.size(), 0.0);
  }
  FitLimits lim;
  lim.max_iterations = kRefitIterations;
  lim.covariance = false;
  Options ro = o;
  ro.multistart = 1;
  std::vector<TestData> boot = tests;
  for (int r = 0; r < b.resamples; ++r) {
    if (cancel && cancel()) return Error{"cancelled", "calibration cancelled"};
    // Replicate r has its own stream: a replicate does not depend on the ones before it.
    std::seed_seq seq{static_cast<uint32_t>(b.seed), static_cast<uint32_t>(r), 0x5eedu};
    std::mt19937_64 rng(seq);
    for (size_t t = 0; t < tests.size(); ++t) {
      double es = 0;
      for (int k = 0; k < burn; ++k) es = rho * es + u[draw(rng, u.size())];
      for (size_t i = 0; i < tests[t].stress_pa.size(); ++i) {
        es = rho * es + u[draw(rng, u.size())];
        boot[t].stress_pa[i] = fit.model_pa[t][i] + es;
      }
    }
    auto f = fit_space(space, boot, ro, {x}, 0, cancel, lim);
    if (!f) {
      if (f.error().code == "cancelled") return f.error();
      continue;  // counted as resamples − refits
    }
    const Fit& bf = f.value().fit;
    ++b.refits;
    for (int i = 0; i < np && i < static_cast<int>(bf.params.size()); ++i) {
      samples[i].push_back(bf.params[i].value);
    }
    for (size_t t = 0; t < tests.size(); ++t) {
      for (size_t i = 0; i < mean_pa[t].size(); ++i) {
        const double v = bf.model_pa[t][i];
        const double d = v - mean_pa[t][i];
        mean_pa[t][i] += d / b.refits;
        m2_pa[t][i] += d * (v - mean_pa[t][i]);
      }
    }
    b.models.push_back(bf.model);
  }
  for (int i = 0; i < np; ++i) {
    std::sort(samples[i].begin(), samples[i].end());
    fit.params[i].boot_ci95_lower = quantile(samples[i], 0.025);
    fit.params[i].boot_ci95_upper = quantile(samples[i], 0.975);
  }
  b.band_lower_pa.resize(tests.size());
  b.band_upper_pa.resize(tests.size());
  const double s2 = b.noise_sd_pa * b.noise_sd_pa;
  for (size_t t = 0; t < tests.size(); ++t) {
    for (size_t i = 0; i < mean_pa[t].size(); ++i) {
      const double var = b.refits > 1 ? m2_pa[t][i] / (b.refits - 1) : kNaN;
      const double h = kZ95 * std::sqrt(var + s2);
      b.band_lower_pa[t].push_back(fit.model_pa[t][i] - h);
      b.band_upper_pa[t].push_back(fit.model_pa[t][i] + h);
    }
  }
  return b;
}

}  // namespace detail

Result<PredictionBand> prediction_band(const Model& central, const std::vector<Model>& replicates,
                                       double noise_sd_pa, const Protocol& protocol) {
  auto c = predict(central, protocol);
  if (!c) return c.error();
  const size_t n = c.value().size();
  std::vector<double> mean(n, 0.0), m2(n, 0.0);
  PredictionBand out;
  for (const auto& m : replicates) {
    auto p = predict(m, protocol);
    if (!p || p.value().size() != n) continue;
    bool finite = true;
    for (double v : p.value()) finite &= std::isfinite(v);
    if (!finite) continue;
    ++out.replicates_used;
    for (size_t i = 0; i < n; ++i) {
      const double v = p.value()[i];
      const double d = v - mean[i];
      mean[i] += d / out.replicates_used;
      m2[i] += d * (v - mean[i]);
    }
  }
  if (out.replicates_used < 2) {
    return Error{"invalid_model", "fewer than two bootstrap replicates can be evaluated"};
  }
  const double s2 = noise_sd_pa * noise_sd_pa;
  for (size_t i = 0; i < n; ++i) {
    const double h = kZ95 * std::sqrt(m2[i] / (out.replicates_used - 1) + s2);
    out.lower_pa.push_back(c.value()[i] - h);
    out.upper_pa.push_back(c.value()[i] + h);
  }
  return out;
}

}  // namespace colonsim::calibration
