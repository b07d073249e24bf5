#include "sqlite_db.hpp"

#include <cstring>

namespace colonsim::jobs::sql {

Stmt& Stmt::bind(int i, std::int64_t v) {
  if (sqlite3_bind_int64(s_, i, v) != SQLITE_OK) db_.fail("bind");
  return *this;
}
Stmt& Stmt::bind(int i, double v) {
  if (sqlite3_bind_double(s_, i, v) != SQLITE_OK) db_.fail("bind");
  return *this;
}
Stmt& Stmt::bind(int i, std::string_view v) {
  if (sqlite3_bind_text64(s_, i, v.data(), v.size(), SQLITE_TRANSIENT, SQLITE_UTF8) != SQLITE_OK)
    db_.fail("bind");
  return *this;
}
Stmt& Stmt::bind_blob(int i, const void* data, std::size_t n) {
  if (sqlite3_bind_blob64(s_, i, n ? data : "", n, SQLITE_TRANSIENT) != SQLITE_OK) db_.fail("bind");
  return *this;
}
Stmt& Stmt::bind_null(int i) {
  if (sqlite3_bind_null(s_, i) != SQLITE_OK) db_.fail("bind");
  return *this;
}

bool Stmt::step() {
  const int rc = sqlite3_step(s_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_.fail("step");
}

int Stmt::exec() {
  while (step()) {
  }
  return sqlite3_changes(db_.handle());
}

std::string Stmt::text(int c) const {
  const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(s_, c));
  if (!p) return {};
  return std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(s_, c)));
}

std::vector<float> Stmt::floats(int c) const {
  const void* p = sqlite3_column_blob(s_, c);
  const int n = sqlite3_column_bytes(s_, c);
  std::vector<float> out(static_cast<std::size_t>(n) / sizeof(float));
  if (p && !out.empty()) std::memcpy(out.data(), p, out.size() * sizeof(float));
  return out;
}

Db::Db(const std::string& path) {
  const int rc =
      sqlite3_open_v2(path.c_str(), &h_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = h_ ? sqlite3_errmsg(h_) : "out of memory";
    if (h_) sqlite3_close(h_);
    h_ = nullptr;
    throw StoreError("cannot open database " + path + ": " + msg);
  }
  sqlite3_busy_timeout(h_, 10000);
  sqlite3_extended_result_codes(h_, 1);
  exec_script("PRAGMA journal_mode=WAL; PRAGMA synchronous=FULL; PRAGMA foreign_keys=ON;");
}

Db::~Db() {
  for (auto& [sql, s] : cache_) sqlite3_finalize(s);
  if (h_) sqlite3_close(h_);
}

Stmt Db::prepare(const char* sql) {
  auto it = cache_.find(sql);
  if (it == cache_.end()) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v3(h_, sql, -1, SQLITE_PREPARE_PERSISTENT, &s, nullptr) != SQLITE_OK)
      fail(std::string("prepare: ") + sql);
    it = cache_.emplace(sql, s).first;
  }
  return Stmt(it->second, *this);
}

void Db::exec_script(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(h_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown";
    sqlite3_free(err);
    throw StoreError(std::string("sqlite: ") + msg);
  }
}

void Db::fail(const std::string& what) const {
  throw StoreError("sqlite " + what + ": " + sqlite3_errmsg(h_));
}

Tx::Tx(Db& db) : db_(db) {
  db_.prepare("BEGIN IMMEDIATE").exec();
}

Tx::~Tx() {
  if (!done_) {
    try {
      db_.prepare("ROLLBACK").exec();
    } catch (...) {  // NOLINT(bugprone-empty-catch): nothing more to do in a destructor
    }
  }
  db_.generation_.fetch_add(1, std::memory_order_acq_rel);
}

void Tx::commit() {
  db_.prepare("COMMIT").exec();
  done_ = true;
}

}  // namespace colonsim::jobs::sql
