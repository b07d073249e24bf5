#pragma once
// Robustness studies: Table I as a distribution over the inputs the paper does not state
// (docs/reproduction.md, "Robustness"). A Latin hypercube design over the varied job-spec
// fields, one sample = one colon shared by every scope and β of the study (so each SC − SDC
// difference is paired), and the summary of the table over the samples: per cell median,
// p05, p95, min, max, the fraction of samples for which each trend criterion holds, and the
// Spearman rank correlation of each input with each cell.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/jobs/spec.hpp"

namespace colonsim::jobs {

/// Most samples of a robustness study (POST /studies "robustness.samples", colonsim study
/// --samples): 64 samples of the 3 × 3 he2019 table are 576 runs, about a day of the coarse
/// mesh on 2 cores.
inline constexpr int kMaxRobustnessSamples = 64;
/// Fewest samples: a band and a rank correlation need at least two.
inline constexpr int kMinRobustnessSamples = 2;
/// Defaults of the he2019-robustness preset.
inline constexpr int kDefaultRobustnessSamples = 16;
inline constexpr std::uint64_t kDefaultRobustnessSeed = 1;
/// Most varied inputs of one study.
inline constexpr int kMaxRobustnessInputs = 16;

/// Two inputs that are not one job-spec field: the time-step factor (numerics.dt_safety and
/// numerics.mass_scaling_dt_s × f, as --step-convergence scales them) and the advance factor
/// (every motion velocity_mm_s × f, so the total advance ∫ v dt × f at the same times).
inline constexpr const char* kStepFactorPointer = "/study/step_factor";
inline constexpr const char* kAdvanceScalePointer = "/study/advance_scale";

/// One varied input: a numeric range [min, max] (uniform) or a list of values (categorical,
/// equally likely).
struct RobustInput {
  std::string pointer;  ///< job-spec JSON pointer, or kStepFactorPointer, ...
  bool categorical = false;
  double min = 0.0, max = 0.0;         ///< in the field's own unit (the unit is in its name)
  std::vector<nlohmann::json> levels;  ///< categorical values
};

/// The he2019-robustness preset's inputs and ranges, each with its source in
/// docs/reproduction.md: wall 1.5–3 mm, friction 0–0.1, lumen 40–60 mm, V apex radius
/// 35–70 mm, advance × 0.9–1, time step × 0.5–1.
std::vector<RobustInput> he2019_robustness_inputs();

/// A Latin hypercube of n points in [0, 1)^d: per dimension, a random permutation of the n
/// strata and a uniform position within each; u[k][j] of sample k, input j. The generator is
/// splitmix64 with its own Fisher–Yates shuffle, so the design is the same for a seed on every
/// platform and standard library.
std::vector<std::vector<double>> latin_hypercube(int n, int d, std::uint64_t seed);

/// The value of input `in` at the unit coordinate u: min + u (max − min) to 9 significant
/// digits, or levels[floor(u L)].
nlohmann::json input_value(const RobustInput& in, double u);

/// A parsed "robustness" member.
struct RobustnessPlan {
  int samples = 0;
  std::uint64_t seed = 0;
  std::vector<RobustInput> inputs;
  /// values[j][k]: input j at sample k (numbers, or the categorical level).
  std::vector<std::vector<nlohmann::json>> values;
  /// The normalized member, stored with the study: {"design": "latin_hypercube", "samples",
  /// "seed", "inputs": [{"pointer", "min", "max" | "levels", "values"}]}.
  nlohmann::json normalized;
};

/// Validates the "robustness" member of POST /studies (errors at /robustness/...) against a
/// normalized job spec of the study (spec_to_json of one of its jobs): a pointer must name a
/// number of that spec (a list of values: any field but scope and beta_deg) or one of the
/// /study/ inputs; min < max; samples from kMinRobustnessSamples to kMaxRobustnessSamples.
/// `defaults`: the inputs when the member gives no "vary" (the preset's); a "vary" entry whose
/// pointer is one of them replaces it, any other is added.
std::optional<RobustnessPlan> parse_robustness(const nlohmann::json& member,
                                               const nlohmann::json& spec_json,
                                               const std::vector<RobustInput>& defaults,
                                               std::vector<FieldError>& errors);

/// Sample k's inputs applied to a normalized job spec (the job-spec fields and the advance
/// factor); the step factor is returned (1 when not varied), for apply_step_factor.
double apply_sample_to_json(const RobustnessPlan& plan, int k, nlohmann::json& spec_json);

/// Order statistics of the values that are there (nullopt ones left out).
struct BandStats {
  int n = 0;  ///< values that are there
  double median = 0, p05 = 0, p95 = 0, min = 0, max = 0;
};
/// The p-quantile, 0 ≤ p ≤ 1, of sorted values by linear interpolation between the order
/// statistics at h = (n − 1) p (Hyndman & Fan type 7, NumPy's default).
double quantile_sorted(const std::vector<double>& sorted, double p);
std::optional<BandStats> band_stats(const std::vector<std::optional<double>>& values);
/// {"n", "median", "p05", "p95", "min", "max", "values"} (nulls where a sample has no value;
/// the statistics null with no value at all).
nlohmann::json band_json(const std::vector<std::optional<double>>& values);

/// Ranks 1..n, ties sharing their average rank.
std::vector<double> average_ranks(const std::vector<double>& x);
/// Spearman's rank correlation of the pairs where both are there: the Pearson correlation of
/// their average ranks; nullopt with fewer than 3 pairs or a constant side.
std::optional<double> spearman(const std::vector<std::optional<double>>& x,
                               const std::vector<std::optional<double>>& y);

/// One run of a robustness study, for robustness_summary.
struct RobustRun {
  int sample = 0;
  std::string scope;
  double beta_deg = 0.0;
  bool finished = false;                       ///< terminal (succeeded, failed, cancelled)
  std::optional<double> final_deformation_mm;  ///< mm
  std::optional<double> drive_stop_mm;         ///< mm
  std::vector<std::string> warnings;
};

/// The table's "robustness" object: {"design", "samples", "seed", "inputs", "rows": [{"beta_deg",
/// "final_deformation_mm": {scope: band}, "difference_mm": {scope: band},
/// "drive_stop_difference_mm": {scope: band}, "sensitivity": {"final_deformation_mm" |
/// "difference_mm": {scope: [{"pointer", "spearman", "n"}]}}}], "trend": {"final" |
/// "drive_stop": [{"id", "scope", "description", "samples_known", "samples_holding",
/// "fraction_holds"}]}, "warned": {"runs", "runs_warned", "runs_failed", "cells": [{"sample",
/// "beta_deg", "scope", "warnings"}], "failed": [{"sample", "beta_deg", "scope"}]},
/// "sensitivity_measure", "complete"}. difference: scope − reference within each sample.
/// `robustness`: the normalized member stored with the study.
nlohmann::json robustness_summary(const nlohmann::json& robustness,
                                  const std::vector<std::string>& scopes,
                                  const std::vector<double>& betas, const std::string& reference,
                                  const std::vector<RobustRun>& runs);

}  // namespace colonsim::jobs
