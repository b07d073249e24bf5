#pragma once
// Studies: a sweep of scopes × droop angles β sharing one base spec, and its Table I
// (final transverse deformation per scope, difference to the reference scope), after
// He, Bai & Zhou 2019, Table I.
#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/store.hpp"

namespace colonsim::jobs {

struct StudyParse {
  nlohmann::json normalized;  ///< the request with preset expanded and defaults filled
  std::string reference;      ///< reference scope, e.g. "SDC"
  /// normalized job specs (spec_to_json), replica-major, then scope-major
  std::vector<nlohmann::json> job_specs;
  /// indices into job_specs in the order to start them (longest_first_order)
  std::vector<size_t> dispatch_order;
  int replicas = 1;  ///< runs per (scope, β); replica k runs at the step × step_factors[k]
  bool step_convergence = false;  ///< "step_convergence": replicas at kStepConvergenceFactors
  std::vector<double> step_factors = {1.0};  ///< study_step_factors(replicas, step_convergence)
  std::vector<FieldError> errors;
  [[nodiscard]] bool ok() const { return errors.empty(); }
};

/// One run of a study, for ordering: scope diameter (m) and droop angle (deg).
struct RunShape {
  double diameter_m = 0.0;  ///< m
  double beta_deg = 0.0;    ///< deg
};

/// Indices of `runs` in the order to start them, longest expected run first, so that no long run
/// starts last on otherwise idle workers: bent (β > 0) before straight, then the thicker scope,
/// then the larger β; ties keep their order. Source: a 6 mm study on AMD EPYC, 2 cores: β = 0
/// runs 75-88 s, β = 30°/45° 156-229 s, the SDC the longest.
std::vector<size_t> longest_first_order(const std::vector<RunShape>& runs);

/// Validates POST /studies: {"preset": "he2019-table1" | "he2019-robustness"} or {"scopes": [...],
/// "betas_deg": [...], "material", "reference", "mesh", and any other job-spec field but scope and
/// beta_deg}. A scope is a preset name or {"name": label, <the fields of a job's scope object>}.
/// "replicas": N (1 to kMaxReplicas) or "step_convergence": true (not both: an error at
/// /step_convergence) runs every cell again at scaled steps. "robustness": {"samples", "seed",
/// "vary"} (or the preset he2019-robustness) runs the table once per sample of a Latin hypercube
/// over the varied inputs (parse_robustness, robustness.hpp): sample k's jobs follow replica k's
/// place (sample- major), every scope and β of a sample with the same inputs; not with replicas or
/// step_convergence. A range the job spec refuses is an error at its end
/// (/robustness/vary/i/min, /max, /values/l).
StudyParse parse_study_request(const nlohmann::json& body,
                               const CalibrationResolver& resolver = {});

/// The column label of a study scope entry: the preset name, or a custom scope's "name".
std::string study_scope_label(const nlohmann::json& entry);

/// One job of a study, as the table needs it.
struct StudyJob {
  JobId id = 0;
  std::string scope;
  double beta_deg = 0.0;
  JobState state = JobState::queued;
  double fraction = 0.0;                       ///< 1
  std::optional<double> final_deformation_mm;  ///< mm, when succeeded
  std::optional<double> max_deformation_mm;    ///< mm, run maximum, when succeeded
  std::optional<double> final_range_mm;        ///< mm, range over the run's last 0.1 s
  std::optional<double> drive_stop_mm;         ///< mm, deformation when the drive stops
  int replica = 0;                             ///< index k of "replicas" (0 = the plain run)
  std::vector<std::string> warnings;           ///< codes of the result's warnings
};

/// Largest "replicas" of a study (POST /studies, colonsim study --replicas).
inline constexpr int kMaxReplicas = 8;

/// 1, time-step factor of replica k: 1, 0.95, 0.90, ... A converged, non-chaotic result does
/// not depend on the step, so the spread over the replicas is a cell's numerical uncertainty.
double replica_step_factor(int k);

/// Scales the time step of replica k: dt_safety and the mass-scaling floor (when on) both by
/// replica_step_factor(k), so the step shrinks in contact too while the added mass stays the
/// same (the floor alone would keep the step and add mass). An error message when the scaled
/// dt_safety falls below kMinDtSafety.
std::optional<std::string> apply_replica(NumericsSpec& numerics, int k);

/// 1, the step factors of a step-convergence study (POST /studies "step_convergence": true,
/// colonsim study --step-convergence): every cell runs at the step × 1, 0.75 and 0.5 (three
/// replicas, scaled as apply_replica scales), and its Table I value must not move with it.
inline constexpr std::array<double, 3> kStepConvergenceFactors = {1.0, 0.75, 0.5};
/// 1 and mm: the tolerance of the step-convergence verdict of a cell, max(2 % of |value at the
/// step × 0.5|, 0.5 mm) (issue 24). Table I's differences are a few mm (the paper's smallest,
/// PDC − SDC at 30°, is +1.2 mm: He, Bai & Zhou 2019, Table I), so a cell that moves by more
/// than 0.5 mm when the step halves is not a number to compare; 2 % keeps the test relative
/// for the large absolute deformations (tens of mm).
inline constexpr double kStepConvergenceRelTol = 0.02;
inline constexpr double kStepConvergenceAbsTolMm = 0.5;

/// 1, the step factor of each of a study's replicas: kStepConvergenceFactors with
/// step_convergence, else replica_step_factor(k) for k < replicas.
std::vector<double> study_step_factors(int replicas, bool step_convergence);

/// Scales the time step by f as apply_replica does (dt_safety and, when on, the mass-scaling
/// floor); `what` names the run in the error message (e.g. "replica 2", "step × 0.5") when the
/// scaled dt_safety falls below kMinDtSafety.
std::optional<std::string> apply_step_factor(NumericsSpec& numerics, double f,
                                             const std::string& what);

/// The step-convergence verdict of one value (mm) run at kStepConvergenceFactors.
struct StepVerdict {
  std::optional<double> spread_mm;     ///< mm, |value at × 1 − value at × 0.5|
  std::optional<double> tolerance_mm;  ///< mm, max(2 % |value at × 0.5|, 0.5 mm)
  std::optional<bool> converged;       ///< spread ≤ tolerance; nullopt when a run is missing
};
/// values: mm, by step factor (values[0] at × 1, values.back() at × 0.5, any in between only
/// reported); nullopt where a run has no result. spread and tolerance are given as soon as the
/// × 1 and × 0.5 values are; converged only when every value is (a failed run at × 0.75 is a
/// step the cell does not survive).
StepVerdict step_convergence_verdict(const std::vector<std::optional<double>>& values);

/// A Table I cell's step-convergence object: {"values", "spread_mm", "tolerance_mm",
/// "converged"} (step_convergence_verdict; null where it has none).
nlohmann::json step_convergence_cell(const std::vector<std::optional<double>>& values);

/// Per scope, mm, indexed by replica (size n); nullopt: no result yet or failed.
using ReplicaValues = std::map<std::string, std::vector<std::optional<double>>>;

/// A Table I row's "replicas" object: {"n", "step_factor", "final_deformation_mm": {scope:
/// spread}, "difference_mm", "max_difference_mm", "drive_stop_difference_mm": {scope: spread}},
/// spread = {"mean", "min", "max", "sd", "values"} over the replicas (null values: no result;
/// sd: sample standard deviation, n − 1, null with fewer than two values).
/// final_mm / max_mm / stop_mm: final, run-maximum and drive-stop deformations.
nlohmann::json replica_summary(int n, const ReplicaValues& final_mm, const ReplicaValues& max_mm,
                               const ReplicaValues& stop_mm, const std::string& reference);
/// The same with the replicas' own step factors (size n: "step_factor" lists them).
nlohmann::json replica_summary(const std::vector<double>& step_factors,
                               const ReplicaValues& final_mm, const ReplicaValues& max_mm,
                               const ReplicaValues& stop_mm, const std::string& reference);

/// A Table I row's "step_convergence" object: {"step_factor": kStepConvergenceFactors,
/// "final_deformation_mm": {scope: cell}, "difference_mm": {scope: cell}} (cell:
/// step_convergence_cell; difference_mm: scope minus reference run by run, scopes other than
/// the reference). final_mm: per scope, by step factor.
nlohmann::json step_convergence_row(const ReplicaValues& final_mm, const std::string& reference);

/// The table's "step_convergence" summary over its rows' difference_mm cells: {"field",
/// "step_factor", "relative_tolerance", "absolute_tolerance_mm", "cells_total",
/// "cells_converged", "cells_not_converged": [{"beta_deg", "scope", "spread_mm",
/// "tolerance_mm"}], "cells_unknown": [{"beta_deg", "scope"}], "converged"}; converged: false
/// once a cell is not, null while one is unknown (or there is none), else true.
nlohmann::json step_convergence_summary(const nlohmann::json& rows);

/// mm: two Table I cells closer than this count as equal in trend_criteria (the printed
/// resolution of colonsim study is 0.01 mm).
inline constexpr double kTrendToleranceMm = 0.01;

/// The paper's claim (docs/reproduction.md, "The scenario") checked on Table I rows, reference
/// SDC only ({"applicable": false, "reason"} otherwise). {"source", "reference", "applicable",
/// "observables": {"final" | "drive_stop" | "max" [| "paper" when every row has
/// paper_difference_mm]: {"field", "holds", ["resolved",] "criteria": [{"id", "scope",
/// "description", "holds", "margin_mm" [, "replicas", "replicas_known", "replicas_holding",
/// "resolved"]}]}}}. Criteria per small scope: "falls_with_beta" (from each β to the next),
/// "negative_at_largest_beta"; "utc_below_pdc" at the largest β. margin_mm: smallest b − a, mm,
/// over the criterion's comparisons a < b (b = 0 for the sign); it holds when margin_mm >
/// kTrendToleranceMm; null while a cell is missing and no comparison fails. resolved: over the
/// replicas with every cell (≥ 2), each comparison's ranges are more than the tolerance apart.
nlohmann::json trend_criteria(const nlohmann::json& rows, const std::string& reference);

/// GET /studies/{id}: id, state, progress, job_ids.
nlohmann::json study_status(const StudyRecord& study, const std::vector<StudyJob>& jobs);
/// GET /studies/{id}/table. Cells are null until their job succeeded. A robustness study's rows
/// are sample 0's, and "robustness" (robustness_summary) is the table over every sample.
nlohmann::json study_table(const StudyRecord& study, const std::vector<StudyJob>& jobs);

/// Table I (study_table's JSON) as CSV, for GET /studies/{id}/table?format=csv and colonsim
/// study's table.csv: a header row, then one row per (β, scope) cell, β in the table's order,
/// scopes in its "scopes" order. Columns: beta_deg (deg), scope, then the row's members for that
/// scope, mm: final_deformation_mm, difference_mm, max_deformation_mm, max_difference_mm,
/// drive_stop_deformation_mm, drive_stop_difference_mm, final_range_mm, paper_difference_mm;
/// warnings (codes joined by ';'), job_id. An empty cell: no value (a cell without a result, the
/// reference's own difference, no paper value). The numbers are written as the JSON writes them.
/// With replicas, the cells are replica 0's (as in the JSON) and the columns replicas (n) and
/// <name>_min, <name>_max for final_deformation_mm, difference_mm, max_difference_mm and
/// drive_stop_difference_mm follow: the range over the replicas with a value. With
/// step_convergence, then difference_mm_step1, difference_mm_step0.75, difference_mm_step0.5,
/// step_spread_mm, step_tolerance_mm and step_converged (true, false or empty) of the row's
/// step_convergence.difference_mm cell (empty for the reference).
std::string study_table_to_csv(const nlohmann::json& table);

/// Reads a study's jobs and results from the store.
std::vector<StudyJob> load_study_jobs(Store& store, const StudyRecord& study);

}  // namespace colonsim::jobs
