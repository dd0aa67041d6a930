#include "daemon/dds_publish_dirs.hpp"

#include "sim/sweep_dir.hpp"

#include <algorithm>
#include <map>
#include <sstream>
#include <thread>

namespace metaroom::dds {

PublishDirsResult publish_sweep_dirs(const std::vector<std::filesystem::path>& dirs,
                                     const PublishDirsOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  Domain domain(o.domain_id, load_cyclone_config(o.config_file));
  std::map<std::string, std::unique_ptr<SweepPublisher>> robots;  // one publisher per robot id
  PublishDirsResult r;
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    Sweep sweep = read_sweep_dir(dirs[i]);
    if (!o.robot.empty()) sweep.robot = o.robot;
    if (sweep.robot.empty()) sweep.robot = "robot";
    auto& pub = robots[sweep.robot];
    if (!pub) {
      pub = std::make_unique<SweepPublisher>(domain, sweep.robot);
      if (!pub->wait_for_daemon(
              std::chrono::milliseconds(static_cast<std::int64_t>(o.discovery_timeout * 1000))))
        throw std::runtime_error("no metaroomd on DDS domain " + std::to_string(o.domain_id) +
                                 " within " +
                                 std::to_string(static_cast<int>(o.discovery_timeout)) + " s");
    }
    if (i > 0 && o.pace > 0)
      std::this_thread::sleep_for(
          std::chrono::milliseconds(static_cast<std::int64_t>(o.pace * 1000)));
    const PublishResult p = pub->publish(sweep, o.publish);
    ++r.sent;
    std::ostringstream line;
    line << "[" << (i + 1) << "/" << dirs.size() << "] " << sweep.robot << "/" << sweep.sweep_id
         << " room " << sweep.room << " (" << sweep.frames.size() << " frames): ";
    if (p.stored) {
      ++r.stored;
      r.max_stored_latency = std::max(r.max_stored_latency, p.seconds_last_frame_to_stored);
      line << "stored in " << static_cast<int>(p.seconds_last_frame_to_stored * 1000) << " ms";
      if (p.attempts > 1) line << " after " << p.attempts << " sends";
      if (p.processed) {
        ++r.processed;
        line << ", processed: observation " << p.observation_id << ", meta-room version "
             << p.metaroom_version;
      } else if (p.failed) {
        ++r.failed;
        line << ", processing failed: " << p.reason;
      }
    } else if (p.rejected) {
      ++r.rejected;
      line << "REJECTED: " << p.reason;
    } else {
      ++r.unacked;
      line << "no ack after " << p.attempts << " sends";
    }
    if (o.progress) o.progress(line.str());
  }
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace metaroom::dds
