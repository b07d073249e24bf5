#pragma once
// Private to the calibration module: parameter spaces, the Ceres fit, diagnostics.
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "colonsim/calibration.hpp"
#include "colonsim/material.hpp"

namespace colonsim::calibration {
/// The base model of `model` as a material of colonsim/material.hpp (an unknown name or a wrong
/// parameter count gives MR3 of c10/c01/c11). Here, not in calibration.hpp, so that the public
/// header stays free of Eigen (the server's translation units include it after <resolv.h>, whose
/// `_res` macro breaks Eigen).
BaseMaterial base_material(const Model& model);
}  // namespace colonsim::calibration

namespace colonsim::calibration::detail {

/// Upper bound of the viscoelastic g_total = Σ g_i: the long-term fraction 1 − Σg stays > 0.
constexpr double kGTotalMax = 0.98;

bool fibre_test(const Model& m, const std::string& orientation);
double elastic_stress(const Model& m, Mode mode, double l, bool fibre);
double lateral_of(const Model& m, Mode mode, double l);
Model oriented(const Model& m, const std::string& orientation);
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
  /// Pa, the data's stress level as a modulus: the largest over tests of the secant P / P_nH at
  /// the first point nearest λ = 1 + (λ_max − 1)/4, P_nH being the nominal stress of a
  /// neo-Hookean C10 = 1 Pa in the test's mode (a neo-Hookean solid gives its C10; the shear
  /// modulus is about 2 c_ref_pa). A quarter of the extension keeps the stiffening of the upper
  /// range out (he2019 to λ 1.6: 55 kPa at λ 1.15 against 180 kPa at the peak).
  double c_ref_pa = 1.0;
};

DataScales data_scales(const std::vector<TestData>& tests, const std::string& fibre_orientation);

/// The internal coordinates x (bounded, O(1)) of one fit and their map to a Model and to the
/// reported parameters.
struct Space {
  std::string effect;
  std::vector<std::string> xname;
  std::vector<double> lo, hi, x0;
  std::vector<double> neutral;  ///< effect coordinates that reduce the model to the base MR3
  int n_base = 3;               ///< the base model's coordinates, first in x
  std::vector<bool> is_log;     ///< x = log10 v; otherwise x = v / xscale
  std::vector<double> xscale;   ///< the linear coordinates' scale
  std::function<Model(const double* x)> model;
  std::vector<std::string> pname, punit;
  std::function<std::vector<double>(const double* x)> values;
  /// The model's stress history for a test; empty = simulate() (homogeneous). The FE-in-the-loop
  /// fit puts the shell strip here.
  std::function<Result<std::vector<double>>(const Model&, const TestData&)> simulator;
};

/// MR3 bounds after options; `mr3` replaces them when given (widened bounds). `effect` is one
/// effect (its variant in `fibre_orientation`: the fibre tests' label, or "gent") or a chain
/// "a+b" whose elements are "name" or "name@variant"; a chain's coordinates are the MR3 ones
/// followed by one block per element, in order.
Space make_space(const std::string& effect, const std::vector<TestData>& tests,
                 const Options& options, const std::map<std::string, Bound>& mr3,
                 const std::string& fibre_orientation);

/// Default MR3 bounds with the options' overrides: the paper's, C10, C01 in [0, 0.06 MPa], C11 in
/// [0, 2.5 MPa]; when the data's stress level c_ref_pa exceeds 0.6 MPa (10× the C10 bound: stiff
/// rubbers, or stresses in the wrong unit) all three times the power of ten that puts the C10
/// bound at 10 c_ref_pa or above.
std::map<std::string, Bound> mr3_bounds(const Options& options, const std::vector<TestData>& tests);

/// Default bounds and initial guess of one base-model parameter (model.cpp, base_defaults).
struct BaseDefault {
  std::string name, unit;
  double lower = 0.0, upper = 0.0, initial = 0.0;
  bool log = false;  ///< log10 coordinate (positive bounds)
};
/// The base model's parameters (base_parameters() order) with bounds that scale with the data's
/// stress level c_ref_pa (DataScales) and its largest I1 − 3 and fibre I4 − 1: the moduli in
/// [0, 100 c_ref] (Yeoh C20 down to −10 c_ref/x, x the largest I1 − 3), Ogden exponents in
/// [0.5, 30] (the third term in [−30, −0.5]), Gent's Jm beyond the data's I1 − 3, the HGO fibre
/// angle in [0, π/2]. MR3 is mr3_bounds()'s.
std::vector<BaseDefault> base_defaults(const std::string& base_model, const DataScales& d);
/// "" when options.base_model is a base model and every options.fixed name is a parameter of it
/// or of an effect with a finite value; else the message.
std::string base_options_error(const Options& o);
/// The Model of base `base_model` with parameter values v (base_parameters() order, SI).
Model base_model_of(const std::string& base_model, const std::vector<double>& v);

/// "a+b@v" -> {"a", "b@v"}; join_chain({"a", "b"}) = "a+b".
std::vector<std::string> split_chain(const std::string& label);
std::string join_chain(const std::vector<std::string>& names);

/// The internal coordinates of `from` at x mapped to those of `to` (same effect, other bounds).
std::vector<double> remap(const Space& from, const Space& to, const std::vector<double>& x);

struct FitOutcome {
  std::vector<double> x;  ///< best internal coordinates
  Fit fit;
};

/// Limits of one fit_space() call: the bootstrap's refits take fewer iterations and skip the
/// covariance.
struct FitLimits {
  int max_iterations = 200;  ///< Levenberg–Marquardt iterations per solve
  bool covariance = true;    ///< std_error, ci95, correlation (else NaN / empty)
};

/// Multi-start bounded least squares. `starts` are tried first, then random ones up to
/// options.multistart in total.
Result<FitOutcome> fit_space(const Space& space, const std::vector<TestData>& tests,
                             const Options& options, std::vector<std::vector<double>> starts,
                             int n_random, const CancelFn& cancel, const FitLimits& limits = {});

/// The AR(1)-sieve residual bootstrap of `fit` (its optimum x in `space`, bootstrap.cpp):
/// fills fit.params[*].boot_ci95_* and returns the replicates and the band on `tests`.
/// Errors: "cancelled".
Result<Bootstrap> bootstrap(const Space& space, const std::vector<TestData>& tests,
                            const Options& options, const std::vector<double>& x, Fit& fit,
                            const CancelFn& cancel);

/// Stats of a model on tests (no parameters counted when k = 0).
FitStats stats_of(const std::vector<TestData>& tests, const std::vector<std::vector<double>>& model,
                  int k);

Diagnostics diagnose(const std::vector<TestData>& tests, const Fit& base);

/// The held-out verdict on a candidate from the per-test held-out RMSE (Pa) of the candidate
/// and of the base, the tests' point counts and which tests count (`use`).
struct HeldOutVerdict {
  double ratio = std::numeric_limits<double>::quiet_NaN();  ///< geometric mean cand/base; inf:
                                                            ///< a test could not be predicted
  double pooled_candidate_pa = std::numeric_limits<double>::quiet_NaN();
  double pooled_base_pa = std::numeric_limits<double>::quiet_NaN();
  std::string failure;  ///< "" when the candidate passes: ratio ≤ 0.97 and, with exactly two
                        ///< tests, the pooled error below the base's
};
HeldOutVerdict held_out_verdict(const std::vector<double>& candidate,
                                const std::vector<double>& base, const std::vector<int>& n,
                                const std::vector<bool>& use);

}  // namespace colonsim::calibration::detail
