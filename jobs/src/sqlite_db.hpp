#pragma once
// Thin RAII over sqlite3: cached prepared statements, typed binds and columns, transactions.
#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include <sqlite3.h>

#include "colonsim/jobs/store.hpp"

namespace colonsim::jobs::sql {

class Db;

/// A cached prepared statement; reset and unbound when this handle goes out of scope.
class Stmt {
 public:
  Stmt(sqlite3_stmt* s, Db& db) : s_(s), db_(db) {}
  Stmt(const Stmt&) = delete;
  Stmt& operator=(const Stmt&) = delete;
  ~Stmt() {
    sqlite3_reset(s_);
    sqlite3_clear_bindings(s_);
  }
  Stmt& bind(int i, std::int64_t v);
  Stmt& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Stmt& bind(int i, double v);
  Stmt& bind(int i, std::string_view v);
  Stmt& bind(int i, const char* v) { return bind(i, std::string_view(v)); }
  Stmt& bind(int i, const std::string& v) { return bind(i, std::string_view(v)); }
  Stmt& bind_blob(int i, const void* data, std::size_t n);
  Stmt& bind_null(int i);
  /// True when a row is available; false when done. Throws StoreError on failure.
  bool step();
  /// Steps to completion; returns sqlite3_changes().
  int exec();
  [[nodiscard]] bool is_null(int c) const { return sqlite3_column_type(s_, c) == SQLITE_NULL; }
  [[nodiscard]] std::int64_t i64(int c) const { return sqlite3_column_int64(s_, c); }
  [[nodiscard]] double f64(int c) const { return sqlite3_column_double(s_, c); }
  [[nodiscard]] std::string text(int c) const;
  [[nodiscard]] std::vector<float> floats(int c) const;

 private:
  sqlite3_stmt* s_;
  Db& db_;
};

class Db {
 public:
  /// Opens with the store's settings (WAL, synchronous=FULL, busy timeout, foreign keys).
  explicit Db(const std::string& path);
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;
  ~Db();
  Stmt prepare(const char* sql);
  /// Runs statements without parameters (schema, pragmas only).
  void exec_script(const char* sql);
  [[nodiscard]] sqlite3* handle() const { return h_; }
  [[noreturn]] void fail(const std::string& what) const;
  /// Count of write transactions ended (committed or rolled back) through Tx on this handle.
  [[nodiscard]] std::uint64_t generation() const {
    return generation_.load(std::memory_order_acquire);
  }

 private:
  friend class Tx;
  sqlite3* h_ = nullptr;
  std::atomic<std::uint64_t> generation_{0};
  std::unordered_map<const char*, sqlite3_stmt*> cache_;
};

/// BEGIN IMMEDIATE ... COMMIT; rolls back unless committed. Bumps Db::generation() when it ends,
/// after the commit (or rollback), so a reader that saw the old value read before it.
class Tx {
 public:
  explicit Tx(Db& db);
  Tx(const Tx&) = delete;
  Tx& operator=(const Tx&) = delete;
  ~Tx();
  void commit();

 private:
  Db& db_;
  bool done_ = false;
};

}  // namespace colonsim::jobs::sql
