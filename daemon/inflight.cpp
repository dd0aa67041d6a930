#include "daemon/inflight.hpp"

#include <fstream>
#include <string>
#include <system_error>

namespace metaroom::daemon {

InflightJournal::InflightJournal(std::filesystem::path dir) : dir_(std::move(dir)) {
  std::filesystem::create_directories(dir_);
}

std::filesystem::path InflightJournal::file(std::int64_t sweep_id) const {
  return dir_ / std::to_string(sweep_id);
}

int InflightJournal::starts(std::int64_t sweep_id) const {
  std::ifstream in(file(sweep_id));
  int n = 0;
  if (!(in >> n) || n < 0) return 0;
  return n;
}

int InflightJournal::begin(std::int64_t sweep_id) {
  const int n = starts(sweep_id) + 1;
  // A process crash keeps the page cache, so no fsync is needed for what this protects against.
  std::ofstream(file(sweep_id), std::ios::trunc) << n << "\n";
  return n;
}

void InflightJournal::end(std::int64_t sweep_id) {
  std::error_code ec;
  std::filesystem::remove(file(sweep_id), ec);
}

void InflightJournal::abandon(std::int64_t sweep_id) {
  const int n = starts(sweep_id) - 1;
  if (n <= 0) {
    end(sweep_id);
    return;
  }
  std::ofstream(file(sweep_id), std::ios::trunc) << n << "\n";
}

}  // namespace metaroom::daemon
