#pragma once
// colonsim study he2019 --robustness (cli_study_robustness.cpp).
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/job_spec.hpp"
#include "colonsim/jobs/robustness.hpp"

namespace colonsim::cli {

struct RobustnessCliOptions {
  std::string mesh = "coarse";
  std::string out;
  bool json = false;
  int workers = 2;
  double end_time_s = std::nan("");                 ///< s; NaN: not given
  nlohmann::json patch = nlohmann::json::object();  ///< --set, already checked
  std::optional<MaterialSpec> material;             ///< --material
  std::vector<double> betas;                        ///< deg
  nlohmann::json scopes = nlohmann::json::array();  ///< study scope entries
  int samples = 16;
  std::uint64_t seed = 1;
  std::vector<std::string> vary;  ///< --vary arguments
};

/// A --vary argument: POINTER=MIN:MAX as {"pointer", "min", "max"}, POINTER=V1,V2,... as
/// {"pointer", "values"}; nullopt and `error` when it is neither.
std::optional<nlohmann::json> parse_vary_arg(const std::string& arg, std::string& error);

/// The POST /studies body the CLI study runs: the options' shared fields, scopes and angles,
/// and "robustness" with the he2019-robustness inputs, each replaced by a `vary` entry of the
/// same pointer, the others added.
nlohmann::json robustness_study_body(const RobustnessCliOptions& o, const nlohmann::json& vary);

/// Runs the study and writes DIR/sample<k>/<scope>_beta<b>/, table.json and table.csv.
int run_robustness_study(const RobustnessCliOptions& o);

}  // namespace colonsim::cli
