// Child process of store_crash_test: commits scenario observations in a loop, and after each
// commit returns prints its index on stdout (unbuffered), i.e. "this one was acked". The parent
// kills it with SIGKILL at a random moment.
//   store_crash_writer DB_PATH
#include "storage/store.hpp"
#include "store_crash_scenario.hpp"

#include <unistd.h>

#include <cstdio>
#include <exception>
#include <string>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: store_crash_writer DB_PATH\n");
    return 2;
  }
  try {
    using namespace metaroom::storage;
    StoreOptions opt;
    opt.zstd_level = 3;
    Store s = Store::open(argv[1], opt);
    const Id room = s.ensure_room("crash-room", "", crash_scenario::kT0);
    // Continue after the last committed observation.
    std::int64_t next = 0;
    for (const auto& o : s.observations(room, 0, 0, 1000000)) {
      next = std::max(next, o.stamp_ns - crash_scenario::kT0 + 1);
    }
    for (std::int64_t i = next;; ++i) {
      s.commit_observation(crash_scenario::commit(room, i));
      const std::string line = std::to_string(i) + "\n";
      if (::write(1, line.data(), line.size()) != static_cast<ssize_t>(line.size())) return 3;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "store_crash_writer: %s\n", e.what());
    return 1;
  }
}
