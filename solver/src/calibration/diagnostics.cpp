// Residual diagnostics of the base fit: the statistics that nominate candidate effects.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>

#include "calibration/internal.hpp"

namespace colonsim::calibration::detail {

namespace {

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
  const size_t n = a.size();
  if (n < 3) return 0.0;
  double ma = 0, mb = 0;
  for (size_t i = 0; i < n; ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= n;
  mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(3);
  os << v;
  return os.str();
}

}  // namespace

Diagnostics diagnose(const std::vector<TestData>& tests, const Fit& base) {
  Diagnostics d;
  const double rmse = std::max(base.stats.rmse_pa, 1e-300);
  double runs = 0, e_runs = 0, v_runs = 0, lag_num = 0, lag_den = 0;
  std::vector<double> r_all, strain_all, r_rate, rate, r_peak, peak, r_hold, hold;
  double sum_load = 0, sum_unload = 0, sum_tail = 0, sum_toe = 0;
  int n_load = 0, n_unload = 0, n_tail = 0, n_toe = 0;
  std::map<std::string, std::pair<double, int>> by_orientation;
  std::vector<double> median_rates;
  std::set<std::string> orientations;
  for (size_t t = 0; t < tests.size(); ++t) {
    const TestData& td = tests[t];
    const size_t n = td.stretch.size();
    std::vector<double> r(n);
    for (size_t i = 0; i < n; ++i) r[i] = td.stress_pa[i] - base.model_pa[t][i];
    // Runs test (Wald–Wolfowitz) of residual signs, summed over tests.
    int np = 0, nm = 0, rr = 0, last = 0;
    for (double v : r) {
      const int s = v > 0 ? 1 : (v < 0 ? -1 : 0);
      if (s == 0) continue;
      (s > 0 ? np : nm)++;
      if (s != last) ++rr;
      last = s;
    }
    const double nn = np + nm;
    if (np > 0 && nm > 0 && nn > 1) {
      runs += rr;
      e_runs += 1.0 + 2.0 * np * nm / nn;
      v_runs += 2.0 * np * nm * (2.0 * np * nm - nn) / (nn * nn * (nn - 1.0));
    }
    for (size_t i = 0; i + 1 < n; ++i) lag_num += r[i] * r[i + 1];
    for (size_t i = 0; i < n; ++i) lag_den += r[i] * r[i];

    double lmin = *std::min_element(td.stretch.begin(), td.stretch.end());
    double lmax = *std::max_element(td.stretch.begin(), td.stretch.end());
    const double range = std::max(lmax - lmin, 1e-12);
    const double eps = 1e-4 * range;
    double running_max = td.stretch[0];
    double hold_start = td.t_s[0];
    bool in_hold = false;
    std::vector<double> rates;
    for (size_t i = 0; i < n; ++i) {
      const size_t a = i > 0 ? i - 1 : 0, b = i + 1 < n ? i + 1 : n - 1;
      const double dl = td.stretch[b] - td.stretch[a];
      const double dt = td.t_s[b] - td.t_s[a];
      const bool loading = dl > eps, unloading = dl < -eps;
      r_all.push_back(r[i]);
      strain_all.push_back(td.stretch[i] - 1.0);
      const double rel = (td.stretch[i] - 1.0) / std::max(lmax - 1.0, 1e-12);
      if (rel >= 0.8) {
        sum_tail += r[i];
        ++n_tail;
      }
      if (rel <= 0.2) {
        sum_toe += r[i];
        ++n_toe;
      }
      if (loading) {
        sum_load += r[i];
        ++n_load;
      }
      if (unloading) {
        sum_unload += r[i];
        ++n_unload;
        d.has_unloading = true;
      }
      if (td.has_time && dt > 0) {
        r_rate.push_back(r[i]);
        rate.push_back(dl / dt);
        if (loading || unloading) rates.push_back(std::abs(dl / dt));
        const bool holding = !loading && !unloading && i > 0;
        if (holding && !in_hold) hold_start = td.t_s[i - 1];
        in_hold = holding;
        if (holding) {
          r_hold.push_back(r[i]);
          hold.push_back(td.t_s[i] - hold_start);
        }
      }
      if (loading && td.stretch[i] < running_max - 0.02 * range) {
        d.has_reloading = true;
      }
      if (loading) {
        r_peak.push_back(r[i]);
        peak.push_back(std::max(0.0, running_max - td.stretch[i]));
      }
      running_max = std::max(running_max, td.stretch[i]);
    }
    if (hold.size() >= 5) d.has_holds = true;
    if (td.has_time) d.has_time = true;
    if (!rates.empty()) {
      std::nth_element(rates.begin(), rates.begin() + rates.size() / 2, rates.end());
      median_rates.push_back(rates[rates.size() / 2]);
      // Within one test: the loading rate spans more than a factor 2 (quartiles).
      std::sort(rates.begin(), rates.end());
      const double q1 = rates[rates.size() / 4], q3 = rates[3 * rates.size() / 4];
      if (q1 > 0 && q3 / q1 > 2.0) d.multiple_rates = true;
    }
    orientations.insert(td.orientation);
    for (size_t i = 0; i < n; ++i) {
      auto& g = by_orientation[td.orientation];
      g.first += r[i];
      g.second += 1;
    }
  }
  if (median_rates.size() >= 2) {
    const auto [mn, mx] = std::minmax_element(median_rates.begin(), median_rates.end());
    if (*mn > 0 && *mx / *mn > 2.0) d.multiple_rates = true;
  }
  d.runs_z = v_runs > 0 ? (runs - e_runs) / std::sqrt(v_runs) : 0.0;
  d.lag1_autocorr = lag_den > 0 ? lag_num / lag_den : 0.0;
  d.corr_strain = pearson(r_all, strain_all);
  d.tail_residual = n_tail ? sum_tail / n_tail / rmse : 0.0;
  d.toe_residual = n_toe ? sum_toe / n_toe / rmse : 0.0;
  d.corr_strain_rate = pearson(r_rate, rate);
  d.load_unload_gap = n_load && n_unload ? (sum_load / n_load - sum_unload / n_unload) / rmse : 0.0;
  d.corr_below_peak = d.has_reloading ? pearson(r_peak, peak) : 0.0;
  d.corr_hold_time = pearson(r_hold, hold);
  d.n_orientations = static_cast<int>(orientations.size());
  if (d.n_orientations >= 2) {
    double mean = 0, ss_tot = 0, ss_between = 0;
    for (double v : r_all) mean += v;
    mean /= std::max<size_t>(1, r_all.size());
    for (double v : r_all) ss_tot += (v - mean) * (v - mean);
    for (const auto& [k, g] : by_orientation) {
      const double m = g.first / g.second;
      ss_between += g.second * (m - mean) * (m - mean);
    }
    d.orientation_eta2 = ss_tot > 0 ? ss_between / ss_tot : 0.0;
  }
  const size_t n_all = r_all.size();
  // Lax on purpose: a nomination only costs a fit; the selection guards against "none".
  d.structured = n_all >= 10 && (d.runs_z < -2.0 || d.lag1_autocorr > 0.3);

  if (n_all < 10) {
    // The runs test and the autocorrelation have no power on so few points: fit the
    // stiffening anyway and let the selection (ΔAIC ≤ −10 on < 10 points) decide. Not slack or
    // compliance: on plain MR3 data they gave 1 false positive in 20 at n = 6 and at n = 8.
    d.nominated["strain_stiffening"] = "only " + std::to_string(n_all) +
                                       " points (< 10): the residual tests cannot see structure, "
                                       "fitted so that the selection decides";
    return d;
  }
  if (!d.structured) return d;
  const std::string structure =
      "runs z " + fmt(d.runs_z) + ", lag-1 autocorrelation " + fmt(d.lag1_autocorr);
  if (d.has_time && (d.has_unloading || d.has_holds || d.multiple_rates)) {
    d.nominated["viscoelastic"] =
        structure + "; history in time (" + std::string(d.has_unloading ? "unloading " : "") +
        (d.has_holds ? "holds " : "") + (d.multiple_rates ? "several rates" : "") +
        "); corr with strain rate " + fmt(d.corr_strain_rate) + ", load-unload gap " +
        fmt(d.load_unload_gap) + ", corr with hold time " + fmt(d.corr_hold_time);
  }
  if (d.has_unloading && (d.has_reloading || std::abs(d.load_unload_gap) > 0.5)) {
    d.nominated["mullins"] = structure + "; load-unload gap " + fmt(d.load_unload_gap) +
                             ", corr with depth below the earlier peak " + fmt(d.corr_below_peak);
  }
  if (d.n_orientations >= 2 && d.orientation_eta2 > 0.05) {
    d.nominated["anisotropy"] = structure + "; " + std::to_string(d.n_orientations) +
                                " orientations explain " + fmt(100 * d.orientation_eta2) +
                                " % of the residual variance";
  }
  // Any structure along the loading curve is a shape the base cannot follow: the elastic-shape
  // effects are all fitted and the selection decides between them.
  {
    const std::string s = structure + "; corr with strain " + fmt(d.corr_strain) +
                          ", residual/RMSE at the top 20 % of strain " + fmt(d.tail_residual) +
                          ", at the bottom 20 % " + fmt(d.toe_residual);
    d.nominated["strain_stiffening"] = s;
    d.nominated["slack"] = s;
    d.nominated["compliance"] = s;
    d.nominated["offset"] = s;
  }
  return d;
}

}  // namespace colonsim::calibration::detail

namespace colonsim::calibration {

namespace {

/// 1/s, the median |dλ/dt| of the moving rows of a history (NaN when nothing moves).
double median_rate(const std::vector<double>& t_s, const std::vector<double>& stretch) {
  const size_t n = stretch.size();
  if (n < 2 || t_s.size() != n) return std::numeric_limits<double>::quiet_NaN();
  const auto [lo, hi] = std::minmax_element(stretch.begin(), stretch.end());
  const double eps = 1e-4 * std::max(*hi - *lo, 1e-12);
  std::vector<double> rates;
  for (size_t i = 1; i < n; ++i) {
    const double dl = stretch[i] - stretch[i - 1], dt = t_s[i] - t_s[i - 1];
    if (std::abs(dl) > eps && dt > 0) rates.push_back(std::abs(dl / dt));
  }
  if (rates.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(rates.begin(), rates.begin() + rates.size() / 2, rates.end());
  return rates[rates.size() / 2];
}

std::string fmt4(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

}  // namespace

CalibratedRange calibrated_range(const std::vector<TestData>& tests) {
  CalibratedRange r;
  bool first = true;
  for (const auto& t : tests) {
    if (t.stretch.empty()) continue;
    const auto [lo, hi] = std::minmax_element(t.stretch.begin(), t.stretch.end());
    r.stretch_min = first ? *lo : std::min(r.stretch_min, *lo);
    r.stretch_max = first ? *hi : std::max(r.stretch_max, *hi);
    first = false;
    if (std::find(r.modes.begin(), r.modes.end(), t.mode) == r.modes.end())
      r.modes.push_back(t.mode);
    if (!t.has_time) continue;
    const double rate = median_rate(t.t_s, t.stretch);
    if (!std::isfinite(rate)) continue;
    r.rate_min_per_s = std::isfinite(r.rate_min_per_s) ? std::min(r.rate_min_per_s, rate) : rate;
    r.rate_max_per_s = std::isfinite(r.rate_max_per_s) ? std::max(r.rate_max_per_s, rate) : rate;
  }
  return r;
}

std::vector<std::string> range_warnings(const CalibratedRange& range, const Protocol& protocol) {
  std::vector<std::string> out;
  if (protocol.stretch.empty()) return out;
  const auto [lo, hi] = std::minmax_element(protocol.stretch.begin(), protocol.stretch.end());
  const double tol = 0.02 * std::max(range.stretch_max - range.stretch_min, 1e-6);
  if (*hi > range.stretch_max + tol || *lo < range.stretch_min - tol) {
    out.push_back("outside_range: the protocol's stretch " + fmt4(*lo) + " to " + fmt4(*hi) +
                  " leaves the calibrated range " + fmt4(range.stretch_min) + " to " +
                  fmt4(range.stretch_max) + ": the prediction is an extrapolation");
  }
  if (std::find(range.modes.begin(), range.modes.end(), protocol.mode) == range.modes.end()) {
    out.push_back("outside_range: mode " + to_string(protocol.mode) +
                  " was not among the calibration tests: the prediction is an extrapolation");
  }
  if (!protocol.t_s.empty() && std::isfinite(range.rate_min_per_s)) {
    const double rate = median_rate(protocol.t_s, protocol.stretch);
    if (std::isfinite(rate) &&
        (rate > 2.0 * range.rate_max_per_s || rate < 0.5 * range.rate_min_per_s)) {
      out.push_back("outside_range: the protocol's stretch rate " + fmt4(rate) +
                    " 1/s leaves the calibrated rates " + fmt4(range.rate_min_per_s) + " to " +
                    fmt4(range.rate_max_per_s) +
                    " 1/s (by more than a factor 2): the prediction is an extrapolation");
    }
  }
  return out;
}

double noise_estimate(const std::vector<TestData>& tests) {
  std::vector<double> d;
  for (const auto& t : tests) {
    const size_t n = t.stress_pa.size();
    for (size_t i = 1; i + 1 < n; ++i) {
      const double h0 = t.t_s[i] - t.t_s[i - 1], h1 = t.t_s[i + 1] - t.t_s[i];
      if (!(h0 > 0 && h1 > 0)) continue;
      const double w = h1 / (h0 + h1);  // weight of y_{i−1} in the interpolation at t_i
      const double di = t.stress_pa[i] - (w * t.stress_pa[i - 1] + (1.0 - w) * t.stress_pa[i + 1]);
      d.push_back(std::abs(di) / std::sqrt(1.0 + w * w + (1.0 - w) * (1.0 - w)));
    }
  }
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return 1.4826 * d[d.size() / 2];
}

}  // namespace colonsim::calibration
