#pragma once
// Raw-byte (de)serialisation of solver state for checkpoints (colonsim/run.hpp,
// RunObserver::on_checkpoint). Values are written as their in-memory bytes, so a double comes
// back bit for bit; the bytes are meant for the same binary on the same machine (the jobs layer
// tags a checkpoint with the binary and refuses another one). Pure: appends to a std::string,
// reads from a std::string_view.
#include <array>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

namespace colonsim {

class StateWriter {
 public:
  explicit StateWriter(std::string& out) : out_(out) {}

  template <class T>
  void pod(const T& v) {
    static_assert(std::is_arithmetic_v<T>, "raw bytes of a number");
    out_.append(reinterpret_cast<const char*>(&v), sizeof v);
  }
  void f64(double v) { pod(v); }
  void i64(long long v) { pod(static_cast<std::int64_t>(v)); }
  void u64(std::size_t v) { pod(static_cast<std::uint64_t>(v)); }
  void boolean(bool v) { pod(static_cast<std::uint8_t>(v ? 1 : 0)); }
  void str(std::string_view s) {
    u64(s.size());
    out_.append(s.data(), s.size());
  }
  /// A section name, checked by StateReader::tag: a reader out of step fails at once.
  void tag(std::string_view name) { str(name); }
  template <class T>
  void vec(const std::vector<T>& v) {
    static_assert(std::is_arithmetic_v<T>, "raw bytes of numbers");
    u64(v.size());
    out_.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  }
  void vec3(const Eigen::Vector3d& v) {
    for (int k = 0; k < 3; ++k) f64(v[k]);
  }
  void vec3s(const std::vector<Eigen::Vector3d>& v) {
    u64(v.size());
    for (const auto& x : v) vec3(x);
  }

 private:
  std::string& out_;
};

/// Reads what StateWriter wrote, in the same order. Every read returns false (and leaves ok()
/// false for good) when the bytes run out or do not match.
class StateReader {
 public:
  explicit StateReader(std::string_view in) : in_(in) {}

  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] bool at_end() const { return in_.empty(); }
  /// Why the first failed read failed ("" while ok()).
  [[nodiscard]] const std::string& error() const { return error_; }

  template <class T>
  bool pod(T& v) {
    static_assert(std::is_arithmetic_v<T>, "raw bytes of a number");
    if (!take(sizeof v, "a number")) return false;
    std::memcpy(&v, in_.data() - sizeof v, sizeof v);
    return true;
  }
  bool f64(double& v) { return pod(v); }
  bool i64(long long& v) {
    std::int64_t x = 0;
    if (!pod(x)) return false;
    v = x;
    return true;
  }
  bool u64(std::size_t& v) {
    std::uint64_t x = 0;
    if (!pod(x)) return false;
    v = static_cast<std::size_t>(x);
    return true;
  }
  bool boolean(bool& v) {
    std::uint8_t x = 0;
    if (!pod(x)) return false;
    v = x != 0;
    return true;
  }
  bool str(std::string& s) {
    std::size_t n = 0;
    if (!u64(n) || !take(n, "a string")) return false;
    s.assign(in_.data() - n, n);
    return true;
  }
  bool tag(std::string_view name) {
    std::string s;
    if (!str(s)) return false;
    if (s != name) return fail("section '" + std::string(name) + "' expected, '" + s + "' found");
    return true;
  }
  template <class T>
  bool vec(std::vector<T>& v) {
    static_assert(std::is_arithmetic_v<T>, "raw bytes of numbers");
    std::size_t n = 0;
    if (!u64(n)) return false;
    if (n > in_.size() / sizeof(T)) return fail("array longer than the bytes left");
    v.resize(n);
    take(n * sizeof(T), "an array");
    std::memcpy(v.data(), in_.data() - n * sizeof(T), n * sizeof(T));
    return true;
  }
  /// vec() of an array whose length must be `n`.
  template <class T>
  bool vec_n(std::vector<T>& v, std::size_t n) {
    if (!vec(v)) return false;
    return v.size() == n || fail("array of " + std::to_string(v.size()) + " where " +
                                 std::to_string(n) + " expected");
  }
  bool vec3(Eigen::Vector3d& v) {
    for (int k = 0; k < 3; ++k)
      if (!f64(v[k])) return false;
    return true;
  }
  bool vec3s(std::vector<Eigen::Vector3d>& v) {
    std::size_t n = 0;
    if (!u64(n)) return false;
    if (n > in_.size() / 24) return fail("array longer than the bytes left");
    v.resize(n);
    for (auto& x : v)
      if (!vec3(x)) return false;
    return true;
  }
  bool vec3s_n(std::vector<Eigen::Vector3d>& v, std::size_t n) {
    if (!vec3s(v)) return false;
    return v.size() == n || fail("array of " + std::to_string(v.size()) + " where " +
                                 std::to_string(n) + " expected");
  }
  bool fail(std::string why) {
    if (ok_) error_ = std::move(why);
    ok_ = false;
    return false;
  }

 private:
  bool take(std::size_t n, const char* what) {
    if (!ok_) return false;
    if (n > in_.size()) return fail(std::string("truncated: ") + what + " is cut off");
    in_.remove_prefix(n);
    return true;
  }
  std::string_view in_;
  bool ok_ = true;
  std::string error_;
};

}  // namespace colonsim
