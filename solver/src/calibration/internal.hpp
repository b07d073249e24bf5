#pragma once
// Private to the calibration module: parameter spaces, the Ceres fit, diagnostics.
#include <functional>
#include <string>
#include <vector>

#include "colonsim/calibration.hpp"

namespace colonsim::calibration::detail {

/// Upper bound of the viscoelastic g_total = Σ g_i: the long-term fraction 1 − Σg stays > 0.
constexpr double kGTotalMax = 0.98;

bool fibre_test(const Model& m, const std::string& orientation);
double elastic_stress(const Model& m, Mode mode, double l, bool fibre);
double true_stretch_compliance(const Model& m, Mode mode, double lm, bool fibre);

/// Scales of the data that set default bounds of the effect parameters.
struct DataScales {
  double p_max_pa = 1.0;      ///< Pa, largest |stress|
  double p_range_pa = 1.0;    ///< Pa, max − min stress
  double l_max = 1.1;         ///< 1, largest stretch
  double i1_max = 0.1;        ///< 1, largest I1 − 3
  double i4_fibre_max = 0.1;  ///< 1, largest λ² − 1 in fibre tests
  double t_total_s = 1.0;     ///< s, longest test duration
  double dt_min_s = 1.0;      ///< s, smallest time step
  double w_ref_pa = 1.0;      ///< Pa, p_max (l_max − 1), an energy scale
};

DataScales data_scales(const std::vector<TestData>& tests, const std::string& fibre_orientation);

/// The internal coordinates x (bounded, O(1)) of one fit and their map to a Model and to the
/// reported parameters.
struct Space {
  std::string effect;
  std::vector<std::string> xname;
  std::vector<double> lo, hi, x0;
  std::vector<double> neutral;  ///< effect coordinates that reduce the model to the base MR3
  std::function<Model(const double* x)> model;
  std::vector<std::string> pname, punit;
  std::function<std::vector<double>(const double* x)> values;
  /// The model's stress history for a test; empty = simulate() (homogeneous). The FE-in-the-loop
  /// fit puts the shell strip here.
  std::function<Result<std::vector<double>>(const Model&, const TestData&)> simulator;
};

/// MR3 bounds after options; `mr3` replaces them when given (widened bounds).
Space make_space(const std::string& effect, const std::vector<TestData>& tests,
                 const Options& options, const std::map<std::string, Bound>& mr3,
                 const std::string& fibre_orientation);

/// Default MR3 bounds with the options' overrides.
std::map<std::string, Bound> mr3_bounds(const Options& options);

struct FitOutcome {
  std::vector<double> x;  ///< best internal coordinates
  Fit fit;
};

/// Multi-start bounded least squares. `starts` are tried first, then random ones up to
/// options.multistart in total.
Result<FitOutcome> fit_space(const Space& space, const std::vector<TestData>& tests,
                             const Options& options, std::vector<std::vector<double>> starts,
                             int n_random, const CancelFn& cancel);

/// Stats of a model on tests (no parameters counted when k = 0).
FitStats stats_of(const std::vector<TestData>& tests, const std::vector<std::vector<double>>& model,
                  int k);

Diagnostics diagnose(const std::vector<TestData>& tests, const Fit& base);

}  // namespace colonsim::calibration::detail
