#pragma once
// RAII wrappers around the SQLite C API: a connection (`Database`) opened with a named pragma
// preset, prepared statements with typed binds (`Statement`), a statement cache, and a
// transaction guard. Every failure throws `SqliteError`, which carries SQLite's extended result
// code and names the operation that failed.
//
// Threading: a Database (and its statements) is used by one thread at a time. Give every thread
// its own connection; in WAL mode readers on their own connections never block the writer.

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

struct sqlite3;
struct sqlite3_stmt;

namespace metaroom::storage {

/// An SQLite failure: `code()` is the extended result code (e.g. SQLITE_CONSTRAINT_UNIQUE),
/// `operation()` names what we were doing ("open /var/x.db", "step INSERT INTO ...").
class SqliteError : public std::runtime_error {
 public:
  SqliteError(int code, std::string operation, const std::string& detail);
  int code() const { return code_; }
  /// The primary result code (code() & 0xff), e.g. SQLITE_CONSTRAINT.
  int primary_code() const { return code_ & 0xff; }
  const std::string& operation() const { return operation_; }

 private:
  int code_;
  std::string operation_;
};

/// Named open presets (like rosbag2's storage presets).
enum class Preset {
  /// Read-write, created if missing; WAL, synchronous=FULL (a commit is fsynced before it
  /// returns), foreign keys on, busy_timeout, WAL autocheckpoint.
  writer,
  /// Read-only open (SQLITE_OPEN_READONLY), query_only, busy_timeout. Never writes, never blocks
  /// the writer (WAL).
  reader,
  /// Like writer but synchronous=OFF: for building synthetic benchmark stores only.
  bulk_load,
};

struct OpenOptions {
  Preset preset = Preset::writer;
  int busy_timeout_ms = 5000;           ///< how long to wait for a lock [ms]
  int wal_autocheckpoint_pages = 1000;  ///< passive checkpoint after this many WAL pages [pages]
  int cache_kib = 16384;                ///< page cache per connection [KiB]
};

class Statement;

/// One SQLite connection.
class Database {
 public:
  Database(const std::string& path, const OpenOptions& options = {});
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;

  /// Runs one or more SQL statements with no parameters and no results (DDL, pragmas).
  void exec(std::string_view sql);
  /// Prepares a new statement (not cached).
  Statement prepare(std::string_view sql);
  /// A prepared statement from the cache, reset and with bindings cleared.
  Statement& cached(const std::string& sql);

  /// Result of `PRAGMA integrity_check`: empty when the database is sound, else SQLite's lines.
  std::vector<std::string> integrity_check();
  /// `PRAGMA wal_checkpoint(PASSIVE|TRUNCATE)`; returns {wal frames, checkpointed frames}.
  std::pair<int, int> checkpoint(bool truncate);
  /// Copies the whole database into `dest_path` with the online backup API, `pages_per_step`
  /// pages at a time so the writer is not held up for long.
  void backup_to(const std::string& dest_path, int pages_per_step = 256);

  std::int64_t last_insert_rowid() const;
  int changes() const;
  bool read_only() const { return read_only_; }
  const std::string& path() const { return path_; }
  sqlite3* handle() { return db_; }

  /// Throws SqliteError for `rc` unless it is SQLITE_OK/ROW/DONE.
  void check(int rc, std::string_view operation) const;

 private:
  sqlite3* db_ = nullptr;
  std::string path_;
  bool read_only_ = false;
  std::unordered_map<std::string, std::unique_ptr<Statement>> cache_;
};

/// A prepared statement. Parameter and column indices: binds are 1-based (SQLite's rule),
/// columns are 0-based.
class Statement {
 public:
  Statement(Database& db, std::string_view sql);
  ~Statement();
  Statement(Statement&& other) noexcept;
  Statement& operator=(Statement&&) = delete;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int index, std::int64_t value);
  Statement& bind(int index, int value) { return bind(index, static_cast<std::int64_t>(value)); }
  Statement& bind(int index, double value);
  Statement& bind(int index, std::string_view text);
  Statement& bind(int index, const char* text) { return bind(index, std::string_view(text)); }
  Statement& bind(int index, const std::string& text) {
    return bind(index, std::string_view(text));
  }
  Statement& bind_blob(int index, const void* data, std::size_t size);
  Statement& bind_blob(int index, const std::vector<std::uint8_t>& blob) {
    return bind_blob(index, blob.data(), blob.size());
  }
  Statement& bind_null(int index);

  /// Steps once: true when a row is available, false when done.
  bool step();
  /// Steps to completion (for statements that return no rows).
  void run();
  /// Resets the statement and clears its bindings.
  void reset();

  bool is_null(int col) const;
  std::int64_t column_int64(int col) const;
  int column_int(int col) const { return static_cast<int>(column_int64(col)); }
  double column_double(int col) const;
  std::string column_text(int col) const;
  std::vector<std::uint8_t> column_blob(int col) const;
  /// Zero-copy view of a blob column; valid until the next step/reset.
  std::pair<const std::uint8_t*, std::size_t> column_blob_view(int col) const;

  const std::string& sql() const { return sql_; }

 private:
  Database* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string sql_;
};

/// BEGIN IMMEDIATE on construction (takes the write lock at once, so a busy database fails here
/// rather than half-way); ROLLBACK in the destructor unless commit() was called.
class Transaction {
 public:
  explicit Transaction(Database& db);
  ~Transaction();
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit();

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace metaroom::storage
