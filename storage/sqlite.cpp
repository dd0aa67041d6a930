#include "storage/sqlite.hpp"

#include <sqlite3.h>

#include <chrono>
#include <thread>

namespace metaroom::storage {

namespace {
std::string shorten(std::string_view sql) {
  constexpr std::size_t kMax = 80;
  std::string s(sql.substr(0, kMax));
  for (char& c : s) {
    if (c == '\n') c = ' ';
  }
  if (sql.size() > kMax) s += "...";
  return s;
}
}  // namespace

SqliteError::SqliteError(int code, std::string operation, const std::string& detail)
    : std::runtime_error("sqlite: " + operation + ": " + detail + " (code " + std::to_string(code) +
                         ")"),
      code_(code),
      operation_(std::move(operation)) {}

Database::Database(const std::string& path, const OpenOptions& options) : path_(path) {
  read_only_ = options.preset == Preset::reader;
  const int flags =
      read_only_ ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  const int rc = sqlite3_open_v2(path.c_str(), &db_, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    const std::string detail = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
    const int ext = db_ ? sqlite3_extended_errcode(db_) : rc;
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw SqliteError(ext, "open " + path, detail);
  }
  sqlite3_extended_result_codes(db_, 1);
  try {
    sqlite3_busy_timeout(db_, options.busy_timeout_ms);
    // Reading the schema makes a file that is not a database fail here, with a clear message,
    // rather than at the first query.
    exec("SELECT count(*) FROM sqlite_master");
    exec("PRAGMA cache_size=" + std::to_string(-options.cache_kib));
    switch (options.preset) {
      case Preset::writer:
        exec("PRAGMA journal_mode=WAL");
        exec("PRAGMA synchronous=FULL");
        exec("PRAGMA foreign_keys=ON");
        exec("PRAGMA wal_autocheckpoint=" + std::to_string(options.wal_autocheckpoint_pages));
        break;
      case Preset::bulk_load:
        exec("PRAGMA journal_mode=WAL");
        exec("PRAGMA synchronous=OFF");
        exec("PRAGMA foreign_keys=ON");
        break;
      case Preset::reader:
        exec("PRAGMA query_only=ON");
        break;
    }
  } catch (const SqliteError& e) {
    cache_.clear();
    sqlite3_close_v2(db_);
    db_ = nullptr;
    throw SqliteError(e.code(), "open " + path, e.what());
  }
}

Database::~Database() {
  cache_.clear();  // statements must be finalized before the connection closes
  if (db_) sqlite3_close_v2(db_);
}

void Database::check(int rc, std::string_view operation) const {
  if (rc == SQLITE_OK || rc == SQLITE_ROW || rc == SQLITE_DONE) return;
  const int ext = db_ ? sqlite3_extended_errcode(db_) : rc;
  throw SqliteError(ext, std::string(operation), db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc));
}

void Database::exec(std::string_view sql) {
  const std::string s(sql);
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, s.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string detail = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw SqliteError(sqlite3_extended_errcode(db_), "exec " + shorten(sql), detail);
  }
}

Statement Database::prepare(std::string_view sql) { return Statement(*this, sql); }

Statement& Database::cached(const std::string& sql) {
  auto it = cache_.find(sql);
  if (it == cache_.end()) {
    it = cache_.emplace(sql, std::make_unique<Statement>(*this, sql)).first;
  } else {
    it->second->reset();
  }
  return *it->second;
}

std::vector<std::string> Database::integrity_check() {
  std::vector<std::string> problems;
  Statement st(*this, "PRAGMA integrity_check");
  while (st.step()) {
    std::string line = st.column_text(0);
    if (line != "ok") problems.push_back(std::move(line));
  }
  return problems;
}

std::pair<int, int> Database::checkpoint(bool truncate) {
  int log = 0;
  int done = 0;
  const int rc = sqlite3_wal_checkpoint_v2(
      db_, nullptr, truncate ? SQLITE_CHECKPOINT_TRUNCATE : SQLITE_CHECKPOINT_PASSIVE, &log, &done);
  if (rc != SQLITE_BUSY) check(rc, "wal_checkpoint");
  return {log, done};
}

void Database::backup_to(const std::string& dest_path, int pages_per_step) {
  sqlite3* dest = nullptr;
  int rc = sqlite3_open_v2(dest_path.c_str(), &dest, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE,
                           nullptr);
  if (rc != SQLITE_OK) {
    std::string detail = dest ? sqlite3_errmsg(dest) : sqlite3_errstr(rc);
    sqlite3_close_v2(dest);
    throw SqliteError(rc, "backup open " + dest_path, detail);
  }
  sqlite3_backup* b = sqlite3_backup_init(dest, "main", db_, "main");
  if (!b) {
    std::string detail = sqlite3_errmsg(dest);
    const int code = sqlite3_extended_errcode(dest);
    sqlite3_close_v2(dest);
    throw SqliteError(code, "backup init " + dest_path, detail);
  }
  do {
    rc = sqlite3_backup_step(b, pages_per_step);
    if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  } while (rc == SQLITE_OK || rc == SQLITE_BUSY || rc == SQLITE_LOCKED);
  sqlite3_backup_finish(b);
  const int final_code = sqlite3_extended_errcode(dest);
  std::string detail = sqlite3_errmsg(dest);
  sqlite3_close_v2(dest);
  if (rc != SQLITE_DONE) throw SqliteError(final_code, "backup to " + dest_path, detail);
}

std::int64_t Database::last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
int Database::changes() const { return sqlite3_changes(db_); }

Statement::Statement(Database& db, std::string_view sql) : db_(&db), sql_(sql) {
  const int rc = sqlite3_prepare_v3(db.handle(), sql_.data(), static_cast<int>(sql_.size()),
                                    SQLITE_PREPARE_PERSISTENT, &stmt_, nullptr);
  db.check(rc, "prepare " + shorten(sql_));
}

Statement::~Statement() {
  if (stmt_) sqlite3_finalize(stmt_);
}

Statement::Statement(Statement&& other) noexcept
    : db_(other.db_), stmt_(other.stmt_), sql_(std::move(other.sql_)) {
  other.stmt_ = nullptr;
}

Statement& Statement::bind(int index, std::int64_t value) {
  db_->check(sqlite3_bind_int64(stmt_, index, value), "bind " + shorten(sql_));
  return *this;
}
Statement& Statement::bind(int index, double value) {
  db_->check(sqlite3_bind_double(stmt_, index, value), "bind " + shorten(sql_));
  return *this;
}
Statement& Statement::bind(int index, std::string_view text) {
  db_->check(
      sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8),
      "bind " + shorten(sql_));
  return *this;
}
Statement& Statement::bind_blob(int index, const void* data, std::size_t size) {
  // A zero-length blob is still a blob (not NULL): sqlite3_bind_zeroblob keeps that distinction.
  const int rc = size == 0 ? sqlite3_bind_zeroblob(stmt_, index, 0)
                           : sqlite3_bind_blob64(stmt_, index, data, size, SQLITE_TRANSIENT);
  db_->check(rc, "bind " + shorten(sql_));
  return *this;
}
Statement& Statement::bind_null(int index) {
  db_->check(sqlite3_bind_null(stmt_, index), "bind " + shorten(sql_));
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  const int ext = sqlite3_extended_errcode(db_->handle());
  std::string detail = sqlite3_errmsg(db_->handle());
  sqlite3_reset(stmt_);
  throw SqliteError(ext, "step " + shorten(sql_), detail);
}

void Statement::run() {
  while (step()) {
  }
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

bool Statement::is_null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
std::int64_t Statement::column_int64(int col) const { return sqlite3_column_int64(stmt_, col); }
double Statement::column_double(int col) const { return sqlite3_column_double(stmt_, col); }
std::string Statement::column_text(int col) const {
  const auto* p = sqlite3_column_text(stmt_, col);
  const int n = sqlite3_column_bytes(stmt_, col);
  return p ? std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n))
           : std::string();
}
std::vector<std::uint8_t> Statement::column_blob(int col) const {
  auto [p, n] = column_blob_view(col);
  return std::vector<std::uint8_t>(p, p + n);
}
std::pair<const std::uint8_t*, std::size_t> Statement::column_blob_view(int col) const {
  const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_, col));
  const int n = sqlite3_column_bytes(stmt_, col);
  return {p, p ? static_cast<std::size_t>(n) : 0};
}

Transaction::Transaction(Database& db) : db_(db) { db_.cached("BEGIN IMMEDIATE").run(); }

Transaction::~Transaction() {
  if (!done_) {
    try {
      db_.cached("ROLLBACK").run();
    } catch (...) {
      // A failed commit may already have rolled back; nothing more to do in a destructor.
    }
  }
}

void Transaction::commit() {
  db_.cached("COMMIT").run();
  done_ = true;
}

}  // namespace metaroom::storage
