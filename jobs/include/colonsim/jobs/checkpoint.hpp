#pragma once
// Checkpoint files of running jobs (docs/deploy.md, "Checkpoints"): one file per job,
// DIR/job-<id>.ckpt, holding the solver's opaque state (RunObserver::on_checkpoint) behind a
// header that names the binary that wrote it and the digest of the job's stored spec. Written
// atomically (a temporary file, fsync, rename over the previous one, fsync of the directory),
// so a crash leaves the previous checkpoint or the new one, never a torn file; a checksum over
// the state refuses a damaged one.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include "colonsim/jobs/store.hpp"

namespace colonsim::jobs {

/// What a checkpoint must match to be resumed from.
struct CheckpointTag {
  std::string binary;       ///< binary_fingerprint() of the writer
  std::string spec_digest;  ///< json_digest of the job's stored spec
  JobId job = 0;
};

/// Version of the file layout (header and checksum); the solver's bytes have their own
/// (kRunCheckpointFormat).
inline constexpr int kCheckpointFileFormat = 1;

/// Digest of the running binary's bytes (/proc/self/exe), computed once; "unknown" when it
/// cannot be read. A checkpoint of another build is refused, whatever its version says.
const std::string& binary_fingerprint();

/// DIR/job-<id>.ckpt
std::filesystem::path checkpoint_path(const std::filesystem::path& dir, JobId id);

/// Writes `state` as job tag.job's checkpoint, replacing the previous one atomically. Creates
/// DIR. Throws std::runtime_error (with errno's text) when a step fails; the previous checkpoint
/// is then intact.
void write_checkpoint(const std::filesystem::path& dir, const CheckpointTag& tag,
                      std::string_view state);

/// The state of job expect.job's checkpoint when its header matches `expect` and its checksum
/// holds. nullopt otherwise: `why` empty when there is no checkpoint, else the reason it is
/// refused (another binary, another spec, damaged).
std::optional<std::string> read_checkpoint(const std::filesystem::path& dir,
                                           const CheckpointTag& expect, std::string& why);

/// Deletes job id's checkpoint (and a temporary file a crash left); true when one existed.
bool remove_checkpoint(const std::filesystem::path& dir, JobId id);

/// Deletes every checkpoint in DIR whose job `keep` says no to (a job that ended, or is gone),
/// and temporary files of jobs not kept. Returns the number of files deleted.
int sweep_checkpoints(const std::filesystem::path& dir, const std::function<bool(JobId)>& keep);

}  // namespace colonsim::jobs
