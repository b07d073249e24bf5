#pragma once
// Calibration of the colon-wall tissue model against homogeneous tests (issue 7,
// docs/calibration.md). Pure: no I/O, no threads. SI units throughout: Pa, s, stretch 1.
//
// Kinematics (incompressible, principal stretches λ1 along the load, λ3 through the thickness,
// σ33 = 0):
//   uniaxial     λ2 = λ3 = λ^-1/2
//   equibiaxial  λ2 = λ,   λ3 = λ^-2
//   pure shear   λ2 = 1,   λ3 = λ^-1
// Nominal stress P11 = (σ11 − σ33)/λ1 = ∂Ŵ/∂λ1 with Ŵ(λ1, λ2) = W(λ1, λ2, 1/(λ1 λ2)).
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "colonsim/job_spec.hpp"
#include "colonsim/result.hpp"

namespace colonsim::calibration {

enum class Mode { uniaxial, equibiaxial, pure_shear };

/// "uniaxial", "equibiaxial", "pure_shear".
std::string to_string(Mode mode);
std::optional<Mode> mode_from_string(const std::string& name);

/// Lateral in-plane stretch λ2 of `mode` at load stretch λ (kinematics above).
double lateral_stretch(Mode mode, double stretch);

/// Effect vocabulary of docs/api.md (without "none").
const std::vector<std::string>& effect_names();
bool is_effect_name(const std::string& name);
/// "slack", "compliance" and "offset": corrected in the fit, never passed to the solver.
bool is_measurement_effect(const std::string& name);

/// Specimen orientation labels and the solver fibre axis each means ("axial" or
/// "circumferential"): longitudinal, axial -> axial; circumferential, hoop -> circumferential.
const std::vector<std::pair<std::string, std::string>>& orientation_vocabulary();
/// The fibre axis of an orientation label (case and spaces ignored); nullopt when the label is
/// not in orientation_vocabulary().
std::optional<std::string> orientation_axis(const std::string& label);

/// One homogeneous test. Rows are in the order they were measured.
struct TestData {
  std::string name;
  Mode mode = Mode::uniaxial;
  std::string orientation;        ///< orientation_vocabulary() label; "" when not stated
  bool has_time = false;          ///< false: t_s is the row index and rate effects are not fitted
  std::vector<double> t_s;        ///< (n) s, strictly increasing
  std::vector<double> stretch;    ///< (n) 1, measured stretch along the load (1 + u / L0)
  std::vector<double> stress_pa;  ///< (n) Pa, measured nominal (first Piola) stress along the load
  /// 1, > 0: the test's weight w in the least squares Σ_tests w Σ_points ρ(r²) (a test of many
  /// points no longer drowns a short one); the reported errors stay unweighted.
  double weight = 1.0;
};

/// Base models (docs/calibration.md, "Base models"): "mooney-rivlin-3" (the default), "yeoh-3",
/// "ogden-1", "ogden-2", "ogden-3", "gent", "hgo".
const std::vector<std::string>& base_model_names();
bool is_base_model(const std::string& name);
/// The parameter (name, unit) of a base model, in order:
///   mooney-rivlin-3  c10_pa, c01_pa, c11_pa
///   yeoh-3           c10_pa, c20_pa, c30_pa                  W = Σ Ci0 (I1−3)^i (Yeoh 1993)
///   ogden-N          mu1_pa, alpha1, ... muN_pa, alphaN      W = Σ 2μp/αp² (Σ λi^αp − 3)
///                                                            (Ogden 1972; shear modulus Σ μp)
///   gent             mu_pa, jm_gent                          W = −(μ Jm/2) ln(1 − (I1−3)/Jm)
///                                                            (Gent 1996)
///   hgo              c10_pa, k1_fibre_pa, k2_fibre, fibre_angle_rad
///                    W = C10 (I1−3) + k1/(2k2)[exp(k2 (I4−1)²) − 1], I4 > 1 (Holzapfel, Gasser
///                    & Ogden 2000, one family at fibre_angle_rad from the material's axis 1)
/// Empty for an unknown name.
std::vector<std::pair<std::string, std::string>> base_parameters(const std::string& base_model);

/// Base MR3 plus one effect, or a chain of them (more_effects). Every parameter is SI; unused ones
/// keep their defaults.
///   MR3:       W = C10 (I1−3) + C01 (I2−3) + C11 (I1−3)(I2−3)              (He, Bai & Zhou 2019)
///   strain_stiffening: + k1/(2 k2) [exp(k2 (I1−3)²) − 1]                   (Demiray-type)
///               or, when jm > 0, − (k1 jm / 2) ln(1 − (I1−3)/jm)           (Gent 1996)
///   anisotropy: + k1/(2 k2) [exp(k2 (I4−1)²) − 1], I4 = λf² > 1, fibre along the load
///               in tests whose orientation is `fibre_orientation` (Holzapfel–Gasser–Ogden
///               2000 fibre term); other tests see no fibre (it is slack there)
///   viscoelastic: QLV (Fung 1981), P(t) = ∫ G(t−s) dPe/ds ds,
///               G(t) = 1 − Σ g_i (1 − exp(−t/τ_i)); Pe is the elastic (instantaneous) stress
///   mullins:   P = η Pe, η = 1 − erf((W_max − W)/m)/r (Ogden & Roxburgh 1999, β = 0)
///   slack:     λ = λ_meas / λ0; P = 0 while λ < 1 (a slack specimen carries no compression)
///   compliance: λ_meas = λ + P(λ)/K (series grips and machine, K = k L0 / A0)
///   offset:    P_meas = P + P0 (a load-cell zero offset: the stress at λ = 1 is not zero)
struct Model {
  /// The base model (base_model_names()); MR3 keeps its constants in c10/c01/c11, the others in
  /// base_params (SI, in the order of base_parameters()). Anisotropic HGO: a test loads the
  /// material's axis 1, or axis 2 when its orientation is circumferential (or hoop).
  std::string base_model = "mooney-rivlin-3";
  std::vector<double> base_params;  ///< SI, base_parameters() order (not MR3)
  double c10_pa = 652.01;           ///< Pa
  double c01_pa = 42.8e3;           ///< Pa
  double c11_pa = 219.1e3;          ///< Pa
  std::string effect = "none";      ///< an effect name or "none"
  std::vector<double> prony_g;      ///< 1, relaxation fractions
  std::vector<double> prony_tau_s;  ///< s, relaxation times
  double k1_pa = 0.0;               ///< Pa, stiffening or fibre
  double k2 = 0.0;                  ///< 1, exponent
  double jm = 0.0;  ///< 1, Gent limit of I1 − 3 (strain_stiffening); 0 = exponential form
  std::string fibre_orientation;                                       ///< anisotropy: fibre tests
  double mullins_r = 0.0;                                              ///< 1, > 1
  double mullins_m_pa = 0.0;                                           ///< Pa
  double slack_stretch = 1.0;                                          ///< 1, λ0
  double series_modulus_pa = std::numeric_limits<double>::infinity();  ///< Pa, K
  double offset_pa = 0.0;                                              ///< Pa, P0
  /// Effects combined with `effect` (a forward-selection chain, in order). Composition: the
  /// measured stretch is mapped by slack then compliance; the elastic stress Pe is MR3 plus
  /// strain_stiffening or the anisotropy fibre (they share k1, k2, so never both); mullins
  /// multiplies it by η; viscoelastic convolves the result; offset is added last.
  std::vector<std::string> more_effects;
};

/// `effect` is `model.effect` or one of `model.more_effects`.
bool has_effect(const Model& model, const std::string& effect);

/// Elastic energy Ŵ(λ1, λ2) in Pa (J/m³) with λ3 = 1/(λ1 λ2). `fibre`: the anisotropy fibre
/// lies along 1 (used only when model.effect == "anisotropy").
double strain_energy(const Model& model, double l1, double l2, bool fibre);
/// Elastic nominal stress P11 = ∂Ŵ/∂λ1 in Pa (σ33 = 0), closed form.
double nominal_stress(const Model& model, double l1, double l2, bool fibre);
/// Analytic uniaxial tangent dP/dλ of the elastic part, Pa (the paper's check, docs/calibration.md
/// §4.4).
double uniaxial_tangent(const Model& model, double stretch);

/// A loading protocol for prediction (POST /calibrations/{id}/predict).
struct Protocol {
  Mode mode = Mode::uniaxial;
  std::vector<double> t_s;      ///< (n) s, strictly increasing (may be empty: quasi-static)
  std::vector<double> stretch;  ///< (n) 1, true specimen stretch along the load
  std::string orientation;      ///< for anisotropy
};

/// Nominal stress history (n) in Pa of `model` under `test`'s stretch history, including the
/// measurement effects (slack, compliance) when `model.effect` is one; `test.stress_pa` unused.
Result<std::vector<double>> simulate(const Model& model, const TestData& test);
/// `model` with the measurement effects (slack, compliance, offset) removed from its chain.
Model without_measurement(const Model& model);
/// Nominal stress (n) in Pa for a protocol. Measurement effects in `model` are ignored.
Result<std::vector<double>> predict(const Model& model, const Protocol& protocol);

/// What the data covered: a prediction outside it is an extrapolation (range_warnings()).
struct CalibratedRange {
  double stretch_min = 1.0, stretch_max = 1.0;  ///< 1, over every test
  /// 1/s, smallest and largest median |dλ/dt| of the loading and unloading segments of the tests
  /// with time (NaN without time).
  double rate_min_per_s = std::numeric_limits<double>::quiet_NaN();
  double rate_max_per_s = std::numeric_limits<double>::quiet_NaN();
  std::vector<Mode> modes;  ///< the modes of the tests
};

CalibratedRange calibrated_range(const std::vector<TestData>& tests);

/// Warnings for a prediction outside `range`: a stretch beyond the calibrated one (by more than
/// 2 % of its span), a rate outside [rate_min / 2, 2 rate_max] when the data had time, a mode
/// the data did not contain. Empty when the protocol stays inside.
std::vector<std::string> range_warnings(const CalibratedRange& range, const Protocol& protocol);

/// Pa, the measurement noise estimated from the data alone: each interior point against the
/// straight line through its neighbours (in time, or row order), d = y_i − (w y_{i−1} +
/// (1 − w) y_{i+1}), σ = 1.4826 median(|d| / sqrt(1 + w² + (1 − w)²)) over every test. The median
/// keeps the kinks of a load history (reversals, holds) from counting as noise; a smooth curve
/// sampled densely contributes its curvature only, h² P''/2.
double noise_estimate(const std::vector<TestData>& tests);

/// A lower and upper bound in the parameter's SI unit.
struct Bound {
  double lower = 0.0;
  double upper = 0.0;
};

/// Fit options. Parameter names are those of Param::name (e.g. "c10_pa", "g1", "tau1_s").
struct Options {
  std::string base_model = "mooney-rivlin-3";  ///< base_model_names()
  bool auto_effects = true;                    ///< "auto": diagnostics nominate the candidates
  std::vector<std::string> effects;            ///< tried when !auto_effects; empty = base alone
  std::map<std::string, Bound> bounds;         ///< overrides of the default bounds
  std::map<std::string, double> initial;       ///< overrides of the default initial guess
  /// Parameters held at a value (SI): out of the fit, of the parameter count of AIC/BIC and of
  /// the uncertainty (std_error 0, the interval the value itself, no correlation).
  std::map<std::string, double> fixed;
  bool widen_bounds = true;  ///< an MR3 upper bound the base fit ends on is widened ×10, ≤ ×1e4
  std::string loss = "none";  ///< "none", "huber", "cauchy"
  double loss_scale = 0.05;   ///< 1, robust-loss scale as a fraction of the largest |stress|
  int multistart = 4;         ///< starts per fit: the initial guess, then seeded random starts
  unsigned seed = 1;          ///< for the random starts; results are deterministic
  bool held_out = true;       ///< leave-one-test-out error when there are ≥ 2 tests
  /// Refits of the selected fit's AR(1)-sieve residual bootstrap (Report::bootstrap); 0 = none.
  /// Capped by the work limit of Bootstrap::resamples.
  int bootstrap_resamples = 200;
  unsigned bootstrap_seed = 1;  ///< replicate b draws from its own stream (seed, b)
};

/// One fitted parameter.
struct Param {
  std::string name;  ///< e.g. "c10_pa"
  std::string unit;  ///< "Pa", "s" or "1"
  double value = 0.0;
  /// s² (JᵀJ)⁻¹ by the delta method, inflated by (1 + ρ)/(1 − ρ) for the residuals' pooled
  /// lag-1 autocorrelation ρ ≥ 0 (the variance of a mean of AR(1) noise), so correlated
  /// residuals do not give flattering errors.
  double std_error = std::numeric_limits<double>::quiet_NaN();
  double ci95_lower = std::numeric_limits<double>::quiet_NaN();  ///< value − 1.96 std_error
  double ci95_upper = std::numeric_limits<double>::quiet_NaN();  ///< value + 1.96 std_error
  /// 2.5 and 97.5 % percentiles of the bootstrap refits (Report::bootstrap); NaN when the fit
  /// was not bootstrapped (only the selected fit is).
  double boot_ci95_lower = std::numeric_limits<double>::quiet_NaN();
  double boot_ci95_upper = std::numeric_limits<double>::quiet_NaN();
  double lower = 0.0, upper = 0.0;
  bool at_bound = false;
  bool fixed = false;  ///< held at its value (Options::fixed)
};

/// Error statistics of one fit. Residual r = measured − model, in Pa.
struct FitStats {
  int n_points = 0;
  int n_params = 0;
  double sse_pa2 = 0.0;  ///< Pa², Σ r²
  double rmse_pa = 0.0;  ///< Pa, sqrt(SSE/n)
  double nrmse = 0.0;    ///< 1, RMSE / (max − min of measured stress)
  double r2 = 0.0;       ///< 1, 1 − SSE/SST
  double aic = 0.0;      ///< n ln(SSE/n) + 2k
  double bic = 0.0;      ///< n ln(SSE/n) + k ln n
  double held_out_rmse_pa = std::numeric_limits<double>::quiet_NaN();  ///< Pa, pooled LOTO
  int iterations = 0;  ///< Ceres iterations of the best start
  bool converged = false;
};

struct Fit {
  std::string effect = "none";
  std::vector<Param> params;
  FitStats stats;
  Model model;
  std::vector<std::vector<double>> model_pa;  ///< per test (n_i) Pa, fitted stress
  std::vector<double> test_rmse_pa;           ///< per test, Pa
  std::vector<double> held_out_test_rmse_pa;  ///< per test, Pa (empty without LOTO)
  /// (n_params x n_params) correlation of the reported parameters (NaN where undefined).
  std::vector<std::vector<double>> correlation;
  double residual_lag1 = 0.0;  ///< 1, pooled within-test lag-1 autocorrelation of the residual
};

/// Residual statistics of the base fit that nominate the candidates.
struct Diagnostics {
  double runs_z = 0.0;  ///< Wald–Wolfowitz runs test z of residual signs (< −2: structure)
  double lag1_autocorr = 0.0;     ///< 1, pooled within-test lag-1 autocorrelation
  double corr_strain = 0.0;       ///< 1, Pearson r with (λ − 1)
  double tail_residual = 0.0;     ///< 1, mean r over the top 20 % of strain / RMSE
  double toe_residual = 0.0;      ///< 1, mean r over the bottom 20 % of strain / RMSE
  double corr_strain_rate = 0.0;  ///< 1, Pearson r with dλ/dt (needs time)
  double load_unload_gap = 0.0;   ///< 1, mean r loading − mean r unloading, / RMSE
  double corr_below_peak = 0.0;   ///< 1, Pearson r with (λ_max,earlier − λ) on reloading
  double orientation_eta2 = 0.0;  ///< 1, share of residual variance between orientations
  double corr_hold_time = 0.0;    ///< 1, Pearson r with time since the stretch stopped changing
  bool structured = false;        ///< the residual is not white noise
  bool has_time = false, has_unloading = false, has_reloading = false, has_holds = false;
  bool multiple_rates = false;
  int n_orientations = 0;
  std::map<std::string, std::string> nominated;  ///< effect -> reason
};

struct Candidate {
  Fit fit;
  double delta_aic = 0.0;  ///< candidate − base
  double delta_bic = 0.0;
  double held_out_base_rmse_pa = std::numeric_limits<double>::quiet_NaN();  ///< Pa, base on
                                                                            ///< the same tests
  double held_out_ratio = std::numeric_limits<double>::quiet_NaN();  ///< 1, geometric mean over
                                                                     ///< tests of held-out RMSE
                                                                     ///< candidate / base
  bool accepted = false;  ///< earns its parameters (docs/calibration.md, "Selection")
  std::string reason;     ///< why it was accepted or rejected
};

/// One step of the forward selection: the effect added and the chain's error after it.
struct ChainStep {
  std::string effect;           ///< the effect added at this step
  double error_after_pa = 0.0;  ///< Pa, RMSE of the chain up to this step
  double delta_aic = 0.0;       ///< against the previous step (the base for the first)
  std::string reason;           ///< why it was accepted
};

/// Residual bootstrap of the selected fit that keeps the residual's autocorrelation
/// (docs/calibration.md §2, "Bootstrap"): an AR(1) sieve. The residual e = measured − fitted is
/// whitened per test, u_i = e_i − ρ e_{i−1} (ρ its pooled lag-1 autocorrelation ρ̂ corrected
/// for its bias, ρ̂ + (1 + 3ρ̂)/m, m the mean test length: Kendall 1954), the centred
/// innovations, scaled by sqrt(n/(n − k)), are drawn with replacement and re-filtered,
/// e*_i = ρ e*_{i−1} + u*_i (after a burn-in, so e* starts stationary); each replicate
/// fitted + e* is refitted from the best fit. Percentile intervals; a pointwise band.
struct Bootstrap {
  std::string method = "ar1_sieve_residual";
  std::string fit;              ///< the effect label of the bootstrapped (selected) fit
  int requested_resamples = 0;  ///< Options::bootstrap_resamples
  /// Replicates drawn: the requested ones, capped so that resamples × points × coordinates
  /// stays within 4e6 (a VHB-size fit gets fewer), never below 50 (unless fewer were asked).
  int resamples = 0;
  int refits = 0;          ///< replicates whose refit succeeded (the statistics use these)
  int max_iterations = 0;  ///< Levenberg–Marquardt iterations allowed per refit
  unsigned seed = 0;
  double ar1_coefficient = 0.0;  ///< 1, ρ of the sieve (bias-corrected), in [−0.99, 0.99]
  /// Pa, the noise of a new measured point: the marginal s.d. of the sieve's process,
  /// sqrt(var(u*)/(1 − ρ²)), not below the fit's sqrt(SSE/(n − k)).
  double noise_sd_pa = 0.0;
  std::vector<Model> models;  ///< each successful refit's model (measurement effects kept)
  /// Per test, per point (Pa): the 95 % prediction band of a new measured point, fitted ±
  /// 1.96 sqrt(var_b(fitted*) + noise_sd²), var_b over the refits.
  std::vector<std::vector<double>> band_lower_pa, band_upper_pa;
};

/// 95 % band of a new measurement under `protocol`: predict(central) ± 1.96 sqrt(var + noise²),
/// var the variance of predict() over `replicates` (those that cannot be evaluated are skipped).
struct PredictionBand {
  std::vector<double> lower_pa, upper_pa;  ///< (n) Pa
  int replicates_used = 0;
};
Result<PredictionBand> prediction_band(const Model& central, const std::vector<Model>& replicates,
                                       double noise_sd_pa, const Protocol& protocol);

struct Report {
  Fit base;
  Diagnostics diagnostics;
  std::vector<Candidate> candidates;
  std::string selected_effect = "none";       ///< the first effect of the chain
  std::vector<std::string> selected_effects;  ///< the chain, in order (empty: none)
  std::vector<ChainStep> steps;               ///< one per effect of the chain
  double error_before_pa = 0.0;               ///< Pa, base RMSE
  double error_after_pa = 0.0;                ///< Pa, RMSE of the selected model
  double improvement_factor = 1.0;            ///< 1, before / after
  Model model;                                ///< selected model, measurement corrections included
  Model material;                             ///< what a job uses: measurement effects removed
  std::map<std::string, Bound> mr3_bounds;    ///< bounds of the base fit after any widening
  std::vector<std::string> notes;             ///< e.g. widened bounds
  /// Effects whose fit was attempted, in order; empty when none was (then no_candidate_reason).
  std::vector<std::string> candidates_tried;
  std::string no_candidate_reason;  ///< why nothing was tried ("" when something was)
  /// Pa, RMSE against the data of `material` alone (what the solver gets: measurement
  /// corrections removed), evaluated on the measured stretch.
  double delivered_material_error_pa = 0.0;
  std::vector<double> delivered_test_rmse_pa;  ///< per test, Pa
  Diagnostics selected_diagnostics;            ///< residual statistics of the selected model
  /// The selected model's residual is still structured (runs z < −2 or lag-1 > 0.3) AND its
  /// RMSE exceeds 1.5 × noise_estimate_pa: structure the size of the noise is not flagged.
  bool residual_unexplained = false;
  double noise_estimate_pa = 0.0;     ///< Pa, noise_estimate() of the data
  CalibratedRange range;              ///< what the data covered
  std::vector<std::string> warnings;  ///< results a user must not take at face value
  Bootstrap bootstrap;                ///< of the selected fit (resamples 0: not run)
};

/// fraction in [0, 1]; stage is a short label ("base", "candidate viscoelastic", ...).
using ProgressFn = std::function<void(double fraction, const std::string& stage)>;
/// Polled between fits and Ceres iterations; true stops with Error{"cancelled"}.
using CancelFn = std::function<bool()>;

/// Fits the base model, diagnoses its residual, fits the candidates and selects one.
/// Errors: "invalid_model" (bad data or options), "cancelled".
Result<Report> calibrate(const std::vector<TestData>& tests, const Options& options,
                         const ProgressFn& progress = {}, const CancelFn& cancel = {});

/// Fits `effect` ("none" = base alone) to `tests` and fills stats (no held-out error).
Result<Fit> fit_model(const std::vector<TestData>& tests, const std::string& effect,
                      const Options& options, const CancelFn& cancel = {});

/// A strip specimen in uniaxial tension for the FE-in-the-loop fit (the paper's method): a flat
/// L x W x t strip of our shell element (membrane only, colonsim/shell.hpp), solved statically
/// by Newton at each grip stretch, the stress being the grip reaction over W t. `clamped`: the
/// grips also hold the lateral motion of the end edges, so the strip does not deform
/// homogeneously (necking between the grips); otherwise the ends slide freely across and the
/// strip is homogeneous (it then reproduces simulate()).
struct StripSpecimen {
  double length_m = 0.03;      ///< m, between the grips
  double width_m = 0.01;       ///< m
  double thickness_m = 0.002;  ///< m
  int elements_along = 6;      ///< 1, rectangles along the length (2 triangles each)
  int elements_across = 3;     ///< 1
  bool clamped = true;
};

/// Nominal stress (Pa) of the strip of MR3 constants `model` at each grip stretch (any order;
/// each solve continues from the nearest earlier one). The effect of `model` is ignored.
/// Errors: "invalid_model" (bad strip, Newton failure).
Result<std::vector<double>> strip_nominal_stress(const Model& model, const StripSpecimen& strip,
                                                 const std::vector<double>& stretch);

/// FE-in-the-loop fit of the MR3 base (C10, C01, C11; bounds, initial guess and multi-start as
/// fit_model) to uniaxial tests of the strip: the residual runs the strip at every point.
/// Errors: "invalid_model" (a test that is not uniaxial, bad data), "cancelled".
Result<Fit> fit_model_fe(const std::vector<TestData>& tests, const StripSpecimen& strip,
                         const Options& options, const CancelFn& cancel = {});

/// The job-facing material set: MR3 constants and the material effect. Density keeps its
/// default (a calibration does not measure it).
MaterialSpec to_material_spec(const Model& material, const std::string& name);

}  // namespace colonsim::calibration
