// TEMPORARY until issue 4 lands: the insertion scenario is not assembled yet.
#include "colonsim/run.hpp"

namespace colonsim {

Result<RunSummary> run(const JobSpec& /*spec*/, RunObserver& /*observer*/) {
  return Error{"not_implemented", "the insertion scenario is not built yet (issue 4)"};
}

}  // namespace colonsim
