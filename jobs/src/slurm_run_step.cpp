#include "colonsim/jobs/slurm_run_step.hpp"

#include <chrono>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/spec.hpp"

namespace colonsim::jobs {

namespace {

/// Keeps the samples for the CSV files and appends progress lines at intervals.
class StepObserver final : public RunObserver {
 public:
  StepObserver(const std::filesystem::path& progress, double interval_s) : interval_s_(interval_s) {
    if (!progress.empty()) out_.open(progress, std::ios::app);
  }
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_progress(const Progress& p) override {
    last_ = p;
    const auto now = std::chrono::steady_clock::now();
    if (out_.is_open() && std::chrono::duration<double>(now - written_).count() >= interval_s_) {
      written_ = now;
      out_ << progress_line(p) << '\n' << std::flush;
    }
  }
  void flush_last() {
    if (out_.is_open()) out_ << progress_line(last_) << '\n' << std::flush;
  }
  std::vector<Sample> samples;

 private:
  std::ofstream out_;
  double interval_s_;
  Progress last_;
  std::chrono::steady_clock::time_point written_{};
};

}  // namespace

int run_step(const RunStepOptions& opt, std::string& error) {
  std::ifstream in(opt.spec);
  if (!in) {
    error = "cannot read " + opt.spec.string();
    return 2;
  }
  std::stringstream text;
  text << in.rdbuf();
  const auto body = nlohmann::json::parse(text.str(), nullptr, false);
  SpecParse parsed;
  if (body.is_discarded()) {
    parsed.errors.push_back({"", "not JSON"});
  } else {
    parsed = parse_job_spec(body);
  }
  if (!parsed.ok()) {
    const auto& e = parsed.errors.front();
    error = opt.spec.string() + ": " + (e.pointer.empty() ? "" : e.pointer + ": ") + e.message;
    write_run_outputs(opt.out, Error{"invalid_spec", error}, {});
    return 2;
  }
  JobSpec spec = parsed.spec;
  if (opt.threads > 0) spec.threads = opt.threads;
  StepObserver obs(opt.progress, opt.progress_interval_s);
  const Result<RunSummary> r = opt.runner ? opt.runner(spec, obs) : colonsim::run(spec, obs);
  if (r.ok()) obs.flush_last();
  if (const std::string why = write_run_outputs(opt.out, r, obs.samples); !why.empty()) {
    error = why;
    return 1;
  }
  if (!r.ok()) {
    error = r.error().code + ": " + r.error().message;
    return 1;
  }
  return 0;
}

}  // namespace colonsim::jobs
