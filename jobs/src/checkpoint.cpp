#include "colonsim/jobs/checkpoint.hpp"

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <stdexcept>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

namespace colonsim::jobs {

namespace {

constexpr char kMagic[8] = {'C', 'S', 'I', 'M', 'C', 'K', 'P', 'T'};

std::uint64_t fnv1a(std::string_view bytes) {
  std::uint64_t h = 1469598103934665603ULL;
  for (const unsigned char c : bytes) h = (h ^ c) * 1099511628211ULL;
  return h;
}

void put_u64(std::string& out, std::uint64_t v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}
void put_str(std::string& out, std::string_view s) {
  put_u64(out, s.size());
  out.append(s.data(), s.size());
}
bool get_u64(std::string_view& in, std::uint64_t& v) {
  if (in.size() < sizeof v) return false;
  std::memcpy(&v, in.data(), sizeof v);
  in.remove_prefix(sizeof v);
  return true;
}
bool get_str(std::string_view& in, std::string& s) {
  std::uint64_t n = 0;
  if (!get_u64(in, n) || n > in.size()) return false;
  s.assign(in.data(), n);
  in.remove_prefix(n);
  return true;
}

[[noreturn]] void fail(const std::string& what, const std::filesystem::path& p) {
  throw std::runtime_error(what + " " + p.string() + ": " + std::strerror(errno));
}

void write_all(int fd, std::string_view bytes, const std::filesystem::path& p) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      errno = e;
      fail("cannot write", p);
    }
    done += static_cast<std::size_t>(n);
  }
}

std::filesystem::path tmp_path(const std::filesystem::path& dir, JobId id) {
  return dir / fmt::format("job-{}.ckpt.tmp", id);
}

/// The job id of a file name job-<id>.ckpt or job-<id>.ckpt.tmp; nullopt for another name.
std::optional<JobId> job_of(const std::string& name) {
  if (name.rfind("job-", 0) != 0) return std::nullopt;
  std::size_t end = name.find(".ckpt");
  if (end == std::string::npos || end <= 4) return std::nullopt;
  const std::string rest = name.substr(end);
  if (rest != ".ckpt" && rest != ".ckpt.tmp") return std::nullopt;
  const std::string digits = name.substr(4, end - 4);
  if (digits.find_first_not_of("0123456789") != std::string::npos || digits.size() > 18)
    return std::nullopt;
  return static_cast<JobId>(std::stoll(digits));
}

}  // namespace

const std::string& binary_fingerprint() {
  static const std::string fp = [] {
    std::ifstream in("/proc/self/exe", std::ios::binary);
    if (!in) return std::string("unknown");
    std::uint64_t h = 1469598103934665603ULL, size = 0;
    std::string buf(1 << 16, '\0');
    while (in) {
      in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
      const auto n = static_cast<std::size_t>(in.gcount());
      for (std::size_t i = 0; i < n; ++i)
        h = (h ^ static_cast<unsigned char>(buf[i])) * 1099511628211ULL;
      size += n;
    }
    return fmt::format("exe-{:016x}-{}", h, size);
  }();
  return fp;
}

std::filesystem::path checkpoint_path(const std::filesystem::path& dir, JobId id) {
  return dir / fmt::format("job-{}.ckpt", id);
}

void write_checkpoint(const std::filesystem::path& dir, const CheckpointTag& tag,
                      std::string_view state) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create " + dir.string() + ": " + ec.message());
  std::string head(kMagic, sizeof kMagic);
  put_u64(head, kCheckpointFileFormat);
  put_str(head, tag.binary);
  put_str(head, tag.spec_digest);
  put_u64(head, static_cast<std::uint64_t>(tag.job));
  put_u64(head, state.size());
  put_u64(head, fnv1a(state));
  const auto tmp = tmp_path(dir, tag.job), final_path = checkpoint_path(dir, tag.job);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
  if (fd < 0) fail("cannot create", tmp);
  write_all(fd, head, tmp);
  write_all(fd, state, tmp);
  if (::fsync(fd) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    fail("cannot fsync", tmp);
  }
  if (::close(fd) != 0) fail("cannot close", tmp);
  if (::rename(tmp.c_str(), final_path.c_str()) != 0) fail("cannot rename onto", final_path);
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) fail("cannot open", dir);
  const int rc = ::fsync(dfd);
  const int e = errno;
  ::close(dfd);
  errno = e;
  if (rc != 0) fail("cannot fsync", dir);
}

std::optional<std::string> read_checkpoint(const std::filesystem::path& dir,
                                           const CheckpointTag& expect, std::string& why) {
  why.clear();
  const auto p = checkpoint_path(dir, expect.job);
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string_view v(bytes);
  if (v.size() < sizeof kMagic || std::memcmp(v.data(), kMagic, sizeof kMagic) != 0) {
    why = "not a checkpoint file";
    return std::nullopt;
  }
  v.remove_prefix(sizeof kMagic);
  std::uint64_t format = 0, job = 0, size = 0, sum = 0;
  std::string binary, digest;
  if (!get_u64(v, format) || format != static_cast<std::uint64_t>(kCheckpointFileFormat)) {
    why = fmt::format("file format {}, this binary reads {}", format, kCheckpointFileFormat);
    return std::nullopt;
  }
  if (!get_str(v, binary) || !get_str(v, digest) || !get_u64(v, job) || !get_u64(v, size) ||
      !get_u64(v, sum)) {
    why = "truncated header";
    return std::nullopt;
  }
  if (binary != expect.binary) {
    why = "written by another binary (" + binary + ", this is " + expect.binary + ")";
    return std::nullopt;
  }
  if (digest != expect.spec_digest) {
    why = "written for another spec";
    return std::nullopt;
  }
  if (static_cast<JobId>(job) != expect.job) {
    why = fmt::format("written for job {}", job);
    return std::nullopt;
  }
  if (size != v.size()) {
    why = fmt::format("state of {} bytes where the header says {}", v.size(), size);
    return std::nullopt;
  }
  if (fnv1a(v) != sum) {
    why = "checksum mismatch (damaged)";
    return std::nullopt;
  }
  return std::string(v);
}

bool remove_checkpoint(const std::filesystem::path& dir, JobId id) {
  std::error_code ec;
  std::filesystem::remove(tmp_path(dir, id), ec);
  return std::filesystem::remove(checkpoint_path(dir, id), ec);
}

int sweep_checkpoints(const std::filesystem::path& dir, const std::function<bool(JobId)>& keep) {
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) return 0;
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    const auto id = job_of(e.path().filename().string());
    if (!id || keep(*id)) continue;
    std::error_code rm;
    if (std::filesystem::remove(e.path(), rm)) ++n;
  }
  return n;
}

}  // namespace colonsim::jobs
