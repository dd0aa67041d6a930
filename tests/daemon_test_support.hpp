#pragma once
// Support for the daemon's process-level tests and benchmark: a synthetic box room rendered
// exactly by a pinhole camera on a pan unit (small, deterministic sweeps), and a real metaroomd
// child process with its own config, private DDS domain, log file and sd_notify socket.

#include "core/sweep.hpp"

#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace metaroom::testing {

/// An axis-aligned box [min, max] (map frame).
struct Box {
  Eigen::Vector3d min, max;
};

/// Ray (o + t d, t > 0) against a box: the entry distance from outside or the exit distance
/// from inside; +inf when missed.
inline double ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Box& b,
                      bool inside) {
  double t0 = -std::numeric_limits<double>::infinity(),
         t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-12) {
      if (o[a] < b.min[a] || o[a] > b.max[a]) return std::numeric_limits<double>::infinity();
      continue;
    }
    double ta = (b.min[a] - o[a]) / d[a], tb = (b.max[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return std::numeric_limits<double>::infinity();
  if (inside) return t1 > 0 ? t1 : std::numeric_limits<double>::infinity();
  return t0 > 0 ? t0 : std::numeric_limits<double>::infinity();
}

/// A sweep of a 5 x 4 x 2.6 m room (plus `objects` inside it) from its centre: `frames` pan
/// positions at tilt 0, width x height pixels, exact depth (mm-rounded on the wire).
inline Sweep render_sweep(const std::string& robot, const std::string& room,
                          const std::string& sweep_id, int frames, int width, int height,
                          const std::vector<Box>& objects, std::int64_t start_ns) {
  const Box walls{{-2.5, -2.0, 0.0}, {2.5, 2.0, 2.6}};
  Sweep s;
  s.robot = robot;
  s.room = room;
  s.sweep_id = sweep_id;
  s.start_ns = start_ns;
  Intrinsics k;
  k.width = width;
  k.height = height;
  k.fx = k.fy = width * 0.9;
  k.cx = (width - 1) / 2.0;
  k.cy = (height - 1) / 2.0;
  for (int f = 0; f < frames; ++f) {
    Frame fr;
    fr.width = width;
    fr.height = height;
    fr.intrinsics = k;
    fr.stamp_ns = start_ns + std::int64_t{f} * 1000000000;
    // Camera optical frame (x right, y down, z forward) looking horizontally at pan angle.
    const double pan = 2.0 * M_PI * f / frames;
    Eigen::Matrix3d R_base_cam;
    R_base_cam << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_base_cam;
    T.translation() = Eigen::Vector3d(0.1, -0.05, 1.4);
    fr.T_map_camera = T;
    fr.cloud_camera.xyz.resize(static_cast<std::size_t>(width * height));
    fr.cloud_camera.rgb.resize(static_cast<std::size_t>(width * height));
    for (int v = 0; v < height; ++v)
      for (int u = 0; u < width; ++u) {
        const Eigen::Vector3d ray_cam((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        const Eigen::Vector3d o = T.translation(), d = T.linear() * ray_cam;
        double t = ray_box(o, d, walls, true);
        std::uint32_t rgb = 0xc0c0c0;
        for (const Box& b : objects) {
          const double tb = ray_box(o, d, b, false);
          if (tb < t) {
            t = tb;
            rgb = 0xc02020;
          }
        }
        const std::size_t i = static_cast<std::size_t>(v * width + u);
        const double z = t;  // ray_cam has z = 1, so t is the depth
        if (!std::isfinite(z) || z > 4.4 || z < 0.55) {
          const float nan = std::numeric_limits<float>::quiet_NaN();
          fr.cloud_camera.xyz[i] = Eigen::Vector3f(nan, nan, nan);
        } else {
          // Depth rounded to 1 mm as the wire carries it, so a resend is bit-identical.
          const double zq = std::round(z * 1000.0) / 1000.0;
          fr.cloud_camera.xyz[i] = (ray_cam * zq).cast<float>();
        }
        fr.cloud_camera.rgb[i] = rgb;
      }
    s.frames.push_back(std::move(fr));
  }
  return s;
}

/// A metaroomd child process.
class Daemon {
 public:
  Daemon(std::string binary, std::filesystem::path dir, int domain_id, std::string extra_toml = "")
      : binary_(std::move(binary)), dir_(std::move(dir)), domain_(domain_id) {
    std::filesystem::create_directories(dir_);
    config_ = dir_ / "metaroomd.toml";
    std::ofstream(config_) << "[store]\npath = \"" << (dir_ / "metaroom.db").string()
                           << "\"\n[dds]\ndomain_id = " << domain_id << "\n"
                           << extra_toml;
  }
  ~Daemon() {
    if (pid_ > 0) {
      kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
    }
    if (notify_fd_ >= 0) close(notify_fd_);
  }

  std::filesystem::path db() const { return dir_ / "metaroom.db"; }
  std::filesystem::path log() const { return dir_ / "metaroomd.log"; }
  const std::filesystem::path& config() const { return config_; }

  /// Starts it with NOTIFY_SOCKET (and WATCHDOG_USEC when `watchdog_usec` > 0) set.
  void start(long watchdog_usec = 0) {
    const std::string sock = (dir_ / "notify.sock").string();
    if (notify_fd_ < 0) {
      std::filesystem::remove(sock);
      notify_fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
      sockaddr_un addr{};
      addr.sun_family = AF_UNIX;
      std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", sock.c_str());
      bind(notify_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
      timeval tv{0, 100000};
      setsockopt(notify_fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    }
    notes_.clear();
    pid_ = fork();
    if (pid_ == 0) {
      const std::string logf = log().string();
      FILE* f = std::freopen(logf.c_str(), "a", stderr);
      (void)f;
      setenv("NOTIFY_SOCKET", sock.c_str(), 1);
      if (watchdog_usec > 0) {
        setenv("WATCHDOG_USEC", std::to_string(watchdog_usec).c_str(), 1);
        setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
      }
      execl(binary_.c_str(), binary_.c_str(), "--config", config_.c_str(),
            static_cast<char*>(nullptr));
      _exit(127);
    }
  }

  /// Reads sd_notify messages until one contains `what` (true) or `timeout` passes.
  bool wait_notify(const std::string& what, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      if (notes_.find(what) != std::string::npos) return true;
      char buf[4096];
      const ssize_t n = recv(notify_fd_, buf, sizeof buf, 0);
      if (n > 0) notes_.append(buf, static_cast<std::size_t>(n)).append("\n");
    }
    return notes_.find(what) != std::string::npos;
  }
  /// Every sd_notify message received so far (since start()).
  const std::string& notifications() const { return notes_; }

  void signal(int sig) { kill(pid_, sig); }

  /// Waits for the process to end; its exit code (128 + signal when killed), -1 on timeout.
  int wait_exit(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      // Drain sd_notify messages: a full datagram queue would block the daemon's sd_notify.
      char buf[4096];
      for (ssize_t n; notify_fd_ >= 0 && (n = recv(notify_fd_, buf, sizeof buf, MSG_DONTWAIT)) > 0;)
        notes_.append(buf, static_cast<std::size_t>(n)).append("\n");
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = 0;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
  }

  void kill9() {
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = 0;
  }

  pid_t pid() const { return pid_; }

  std::string log_text() const {
    std::ifstream in(log());
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }

 private:
  std::string binary_;
  std::filesystem::path dir_;
  std::filesystem::path config_;
  int domain_;
  pid_t pid_ = 0;
  int notify_fd_ = -1;
  std::string notes_;
};

/// A private DDS domain id per process (tests run in parallel).
inline int private_domain(int salt = 0) { return 1 + (getpid() * 7 + salt) % 200; }

}  // namespace metaroom::testing
