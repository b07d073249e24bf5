// `colonsim study he2019 [--mesh coarse|default|fine] --out DIR [--json]` (placeholder body
// replaced below once the run works).
#include "cli.hpp"

namespace colonsim::cli {
void add_study(CLI::App& app, Action& action);
}
