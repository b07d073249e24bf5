// libFuzzer target: request body bytes -> parse_json_body -> parse_job_spec / parse_study_request.
// Invariants (a violation aborts): no exception escapes; every error has a pointer that starts
// with '/' or is empty; a valid spec's normalized JSON (spec_to_json) parses again and is valid;
// a valid study's job specs are valid jobs.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/study.hpp"

using namespace colonsim::jobs;

namespace {
void check_errors(const std::vector<FieldError>& errors) {
  for (const auto& e : errors)
    if (!e.pointer.empty() && e.pointer[0] != '/') std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  std::string error;
  const auto body = parse_json_body(text, error);
  if (!body) {
    if (error.empty()) std::abort();
    return 0;
  }
  const SpecParse job = parse_job_spec(*body);
  check_errors(job.errors);
  if (job.ok()) {
    const auto again = parse_job_spec(spec_to_json(job.spec));
    if (!again.ok()) std::abort();
  }
  const StudyParse study = parse_study_request(*body);
  check_errors(study.errors);
  if (study.ok()) {
    if (study.job_specs.empty()) std::abort();
    for (const auto& s : study.job_specs)
      if (!parse_job_spec(s).ok()) std::abort();
  }
  (void)json_digest(*body);
  return 0;
}
