// Ingest: frame validation (every check has a test that trips it), conversion of depth16_mm and
// pointcloud2 frames to core frames (checked against a direct pinhole projection), and sweep
// assembly (completion, order, resends, mismatches, limits, timeouts).

#include "daemon/dds_sweep_frame.hpp"
#include "daemon/ingest_assembler.hpp"
#include "daemon/ingest_validate.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <random>

namespace {

using metaroom::daemon::AssemblyEvent;
using metaroom::daemon::FrameMessage;
using metaroom::daemon::IngestParams;
using metaroom::daemon::SweepAssembler;
using metaroom::daemon::validate_frame;
using Kind = AssemblyEvent::Kind;

// A small depth16 frame: a tilted plane 1.5-2.5 m away, with RGB and a few "no return" pixels.
FrameMessage make_frame(std::uint32_t index, std::uint32_t count, std::uint32_t w = 32,
                        std::uint32_t h = 24, const std::string& sweep = "s1") {
  FrameMessage f;
  f.robot = "robot-1";
  f.room = "kitchen";
  f.sweep_id = sweep;
  f.frame_index = index;
  f.frame_count = count;
  f.stamp_ns = 1797000000000000000 + std::int64_t{index} * 100000000;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.2 * index, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(1.0, 2.0, 1.2);
  f.t_map_camera = metaroom::daemon::to_row_major(T);
  f.intrinsics = {w * 0.8, w * 0.8, (w - 1) / 2.0, (h - 1) / 2.0, w, h};
  f.encoding = metaroom::daemon::kEncodingDepth16;
  f.width = w;
  f.height = h;
  f.depth_mm.resize(std::size_t{w} * h);
  f.rgb.resize(std::size_t{w} * h * 3);
  for (std::uint32_t v = 0; v < h; ++v)
    for (std::uint32_t u = 0; u < w; ++u) {
      const std::size_t i = std::size_t{v} * w + u;
      f.depth_mm[i] = static_cast<std::uint16_t>((u + v) % 7 == 0 ? 0 : 1500 + 30 * u + 10 * v);
      f.rgb[3 * i] = static_cast<std::uint8_t>(u);
      f.rgb[3 * i + 1] = static_cast<std::uint8_t>(v);
      f.rgb[3 * i + 2] = static_cast<std::uint8_t>(index);
    }
  return f;
}

const IngestParams kLimits{};

TEST(IngestValidate, AWellFormedFrameIsAccepted) {
  EXPECT_EQ(validate_frame(make_frame(0, 3), kLimits), "");
}

struct BadCase {
  const char* name;
  void (*spoil)(FrameMessage&);
  const char* expected;  // a part of the reason
};

const BadCase kBadCases[] = {
    {"empty robot", [](FrameMessage& f) { f.robot.clear(); }, "robot is empty"},
    {"empty sweep id", [](FrameMessage& f) { f.sweep_id.clear(); }, "sweep_id is empty"},
    {"long room id", [](FrameMessage& f) { f.room.assign(200, 'r'); }, "room is 200 bytes"},
    {"control char", [](FrameMessage& f) { f.robot = "a\nb"; }, "control character"},
    {"zero frame count", [](FrameMessage& f) { f.frame_count = 0; }, "frame_count is 0"},
    {"huge frame count", [](FrameMessage& f) { f.frame_count = 1000; }, "exceeds the limit of 64"},
    {"index beyond count", [](FrameMessage& f) { f.frame_index = 3; }, "not below frame_count 3"},
    {"no stamp", [](FrameMessage& f) { f.stamp_ns = 0; }, "stamp is not set"},
    {"stamp a day ahead",
     [](FrameMessage& f) {
       f.stamp_ns =
           std::chrono::duration_cast<std::chrono::nanoseconds>(
               (std::chrono::system_clock::now() + std::chrono::hours(24)).time_since_epoch())
               .count();
     },
     "s ahead of this machine's clock"},
    {"NaN pose",
     [](FrameMessage& f) { f.t_map_camera[3] = std::numeric_limits<double>::quiet_NaN(); },
     "t_map_camera has a NaN or Inf"},
    {"Inf pose",
     [](FrameMessage& f) { f.t_map_camera[5] = std::numeric_limits<double>::infinity(); },
     "t_map_camera has a NaN or Inf"},
    {"scaled pose", [](FrameMessage& f) { f.t_map_camera[0] *= 2.0; }, "not rigid"},
    {"sheared pose", [](FrameMessage& f) { f.t_map_camera[1] += 0.3; }, "not rigid"},
    {"reflecting pose",
     [](FrameMessage& f) {
       for (int c = 0; c < 3; ++c) f.t_map_camera[static_cast<std::size_t>(c)] *= -1.0;
     },
     "determinant -1"},
    {"projective last row", [](FrameMessage& f) { f.t_map_camera[12] = 0.1; }, "last row"},
    {"far translation", [](FrameMessage& f) { f.t_map_camera[3] = 1e6; }, "beyond 10 km"},
    {"bad odometry",
     [](FrameMessage& f) {
       metaroom::daemon::OdometryMessage o;
       o.t_odom_base.fill(0.0);
       f.odometry = o;
     },
     "odometry t_odom_base"},
    {"zero width", [](FrameMessage& f) { f.width = 0; }, "is empty"},
    {"absurd size",
     [](FrameMessage& f) {
       f.width = 100000;
       f.intrinsics.width = 100000;
     },
     "exceeds the limit of 1920x1080"},
    {"intrinsics size mismatch", [](FrameMessage& f) { f.intrinsics.width = 33; },
     "differs from the frame size"},
    {"negative focal length", [](FrameMessage& f) { f.intrinsics.fx = -1.0; },
     "focal lengths are not positive"},
    {"NaN principal point",
     [](FrameMessage& f) { f.intrinsics.cx = std::numeric_limits<double>::quiet_NaN(); },
     "intrinsics are not finite"},
    {"short depth", [](FrameMessage& f) { f.depth_mm.pop_back(); }, "depth_mm has 767 values"},
    {"short rgb", [](FrameMessage& f) { f.rgb.resize(10); }, "rgb has 10 bytes"},
    {"unknown encoding", [](FrameMessage& f) { f.encoding = "jpeg"; }, "unknown encoding 'jpeg'"},
    {"detection score",
     [](FrameMessage& f) {
       f.detections.push_back({"chair", 0, 0, 3, 3, 1.5});
     },
     "score is not in [0, 1]"},
    {"detection box",
     [](FrameMessage& f) {
       f.detections.push_back({"chair", 0, 0, 40, 3, 0.5});
     },
     "box is not inside the image"},
};

TEST(IngestValidate, EveryKindOfBadFrameIsRejectedWithAReasonNamingTheProblem) {
  for (const BadCase& c : kBadCases) {
    FrameMessage f = make_frame(1, 3);
    c.spoil(f);
    const std::string reason = validate_frame(f, kLimits);
    EXPECT_NE(reason.find(c.expected), std::string::npos)
        << c.name << ": got '" << reason << "', expected it to contain '" << c.expected << "'";
  }
}

FrameMessage as_pointcloud2(const FrameMessage& depth) {
  metaroom::Sweep sweep;
  sweep.robot = depth.robot;
  sweep.room = depth.room;
  sweep.sweep_id = depth.sweep_id;
  sweep.frames.push_back(metaroom::daemon::to_core_frame(depth));
  FrameMessage m = metaroom::dds::to_message(sweep, sweep.frames[0], depth.frame_index,
                                             metaroom::dds::FrameEncoding::pointcloud2);
  m.frame_count = depth.frame_count;
  return m;
}

TEST(IngestValidate, BadPointCloud2LayoutsAreRejected) {
  const FrameMessage good = as_pointcloud2(make_frame(0, 2));
  ASSERT_EQ(validate_frame(good, kLimits), "");
  FrameMessage f = good;
  f.is_bigendian = true;
  EXPECT_NE(validate_frame(f, kLimits).find("big-endian"), std::string::npos);
  f = good;
  f.fields.erase(f.fields.begin() + 2);
  EXPECT_NE(validate_frame(f, kLimits).find("field 'z' is missing"), std::string::npos);
  f = good;
  f.fields[0].datatype = 8;
  EXPECT_NE(validate_frame(f, kLimits).find("FLOAT32 (7) is required"), std::string::npos);
  f = good;
  f.fields[1].offset = 14;
  EXPECT_NE(validate_frame(f, kLimits).find("beyond point_step"), std::string::npos);
  f = good;
  f.data.resize(f.data.size() - 1);
  EXPECT_NE(validate_frame(f, kLimits).find("row_step * height"), std::string::npos);
  f = good;
  f.row_step = 3;
  EXPECT_NE(validate_frame(f, kLimits).find("row_step 3 < point_step * width"), std::string::npos);
  f = good;
  f.point_step = 0;
  EXPECT_NE(validate_frame(f, kLimits).find("point_step is 0"), std::string::npos);
}

TEST(IngestConvert, DepthPixelsBackProjectOntoTheirOwnPixelAndDepth) {
  const FrameMessage f = make_frame(2, 3);
  const metaroom::Frame core = metaroom::daemon::to_core_frame(f);
  ASSERT_EQ(core.cloud_camera.size(), std::size_t{f.width} * f.height);
  ASSERT_TRUE(core.cloud_camera.has_rgb());
  EXPECT_TRUE(core.T_map_camera.isApprox(metaroom::daemon::to_isometry(f.t_map_camera)));
  for (std::uint32_t v = 0; v < f.height; ++v)
    for (std::uint32_t u = 0; u < f.width; ++u) {
      const std::size_t i = std::size_t{v} * f.width + u;
      const Eigen::Vector3f& p = core.cloud_camera.xyz[i];
      if (f.depth_mm[i] == 0) {
        EXPECT_TRUE(std::isnan(p.x()) && std::isnan(p.y()) && std::isnan(p.z()));
        continue;
      }
      // Project back with the pinhole model: the pixel and the depth must come out again.
      EXPECT_NEAR(p.z(), f.depth_mm[i] / 1000.0, 1e-6);
      EXPECT_NEAR(f.intrinsics.fx * p.x() / p.z() + f.intrinsics.cx, u, 1e-3);
      EXPECT_NEAR(f.intrinsics.fy * p.y() / p.z() + f.intrinsics.cy, v, 1e-3);
      EXPECT_EQ(core.cloud_camera.rgb[i], (u << 16) | (v << 8) | 2u);
    }
}

TEST(IngestConvert, CoreFramesSurviveBothWireEncodings) {
  const FrameMessage depth = make_frame(1, 2);
  metaroom::Sweep sweep;
  sweep.robot = depth.robot;
  sweep.room = depth.room;
  sweep.sweep_id = depth.sweep_id;
  sweep.frames.push_back(metaroom::daemon::to_core_frame(depth));
  sweep.frames.push_back(sweep.frames[0]);
  const metaroom::Frame& original = sweep.frames[0];
  for (auto enc :
       {metaroom::dds::FrameEncoding::depth16_mm, metaroom::dds::FrameEncoding::pointcloud2}) {
    const FrameMessage m = metaroom::dds::to_message(sweep, original, 1, enc);
    ASSERT_EQ(validate_frame(m, kLimits), "");
    const metaroom::Frame back = metaroom::daemon::to_core_frame(m);
    ASSERT_EQ(back.cloud_camera.size(), original.cloud_camera.size());
    EXPECT_EQ(back.cloud_camera.rgb, original.cloud_camera.rgb);
    EXPECT_TRUE(back.T_map_camera.isApprox(original.T_map_camera));
    for (std::size_t i = 0; i < back.cloud_camera.size(); ++i) {
      const Eigen::Vector3f& a = original.cloud_camera.xyz[i];
      const Eigen::Vector3f& b = back.cloud_camera.xyz[i];
      if (!a.allFinite()) {
        EXPECT_FALSE(b.allFinite());
        continue;
      }
      // depth16 rounds z to 1 mm (x, y follow z); pointcloud2 is exact.
      EXPECT_LT((a - b).norm(), 2e-3f) << i;
    }
  }
}

TEST(IngestAssembler, FramesInAnyOrderMakeOneSweepInIndexOrder) {
  SweepAssembler a(kLimits);
  const auto t0 = SweepAssembler::Clock::now();
  std::vector<std::uint32_t> order = {3, 0, 4, 1, 2};
  for (std::size_t k = 0; k < order.size(); ++k) {
    AssemblyEvent e = a.add(make_frame(order[k], 5), t0);
    if (k + 1 < order.size()) {
      EXPECT_EQ(e.kind, Kind::pending);
      EXPECT_EQ(a.pending(), 1u);
    } else {
      ASSERT_EQ(e.kind, Kind::complete) << e.reason;
      ASSERT_TRUE(e.sweep);
      EXPECT_EQ(e.sweep->robot, "robot-1");
      EXPECT_EQ(e.sweep->room, "kitchen");
      EXPECT_EQ(e.sweep->sweep_id, "s1");
      ASSERT_EQ(e.sweep->frames.size(), 5u);
      for (std::uint32_t i = 0; i < 5; ++i)
        EXPECT_EQ(e.sweep->frames[i].stamp_ns, make_frame(i, 5).stamp_ns);
      EXPECT_EQ(e.sweep->start_ns, make_frame(0, 5).stamp_ns);
    }
  }
  EXPECT_EQ(a.pending(), 0u);
  EXPECT_EQ(a.pending_bytes(), 0u);
}

TEST(IngestAssembler, AResentFrameIsIgnoredButADifferentFrameWithTheSameIndexRejectsTheSweep) {
  SweepAssembler a(kLimits);
  const auto t0 = SweepAssembler::Clock::now();
  EXPECT_EQ(a.add(make_frame(0, 3), t0).kind, Kind::pending);
  EXPECT_EQ(a.add(make_frame(0, 3), t0).kind, Kind::ignored);
  FrameMessage other = make_frame(0, 3);
  other.stamp_ns += 5;
  const AssemblyEvent e = a.add(other, t0);
  EXPECT_EQ(e.kind, Kind::rejected);
  EXPECT_NE(e.reason.find("duplicate frame index 0"), std::string::npos) << e.reason;
  EXPECT_EQ(a.pending(), 0u);
  // The rest of the rejected sweep is dropped quietly: the robot has its answer.
  EXPECT_EQ(a.add(make_frame(1, 3), t0).kind, Kind::ignored);
}

TEST(IngestAssembler, FramesThatDisagreeAboutCountOrRoomRejectTheSweep) {
  SweepAssembler a(kLimits);
  const auto t0 = SweepAssembler::Clock::now();
  EXPECT_EQ(a.add(make_frame(0, 3), t0).kind, Kind::pending);
  AssemblyEvent e = a.add(make_frame(1, 4), t0);
  EXPECT_EQ(e.kind, Kind::rejected);
  EXPECT_NE(e.reason.find("frame count mismatch: frame 1 says 4, earlier frames said 3"),
            std::string::npos)
      << e.reason;

  FrameMessage f0 = make_frame(0, 2, 32, 24, "s2");
  FrameMessage f1 = make_frame(1, 2, 32, 24, "s2");
  f1.room = "office";
  EXPECT_EQ(a.add(f0, t0).kind, Kind::pending);
  e = a.add(f1, t0);
  EXPECT_EQ(e.kind, Kind::rejected);
  EXPECT_NE(e.reason.find("room mismatch"), std::string::npos) << e.reason;
}

TEST(IngestAssembler, AnInvalidFrameRejectsItsSweepOnlyAndOtherSweepsStillComplete) {
  SweepAssembler a(kLimits);
  const auto t0 = SweepAssembler::Clock::now();
  EXPECT_EQ(a.add(make_frame(0, 2, 32, 24, "good"), t0).kind, Kind::pending);
  FrameMessage bad = make_frame(0, 2, 32, 24, "bad");
  bad.encoding = "png";
  AssemblyEvent e = a.add(bad, t0);
  EXPECT_EQ(e.kind, Kind::rejected);
  EXPECT_EQ(e.key.sweep_id, "bad");
  EXPECT_NE(e.reason.find("frame 0: unknown encoding 'png'"), std::string::npos) << e.reason;
  e = a.add(make_frame(1, 2, 32, 24, "good"), t0);
  EXPECT_EQ(e.kind, Kind::complete);
  EXPECT_EQ(e.key.sweep_id, "good");
}

TEST(IngestAssembler, IncompleteSweepsTimeOutAndAResendAfterwardsIsAssembledAfresh) {
  IngestParams limits;
  limits.sweep_timeout = 2.0;
  SweepAssembler a(limits);
  const auto t0 = SweepAssembler::Clock::now();
  EXPECT_EQ(a.add(make_frame(0, 3), t0).kind, Kind::pending);
  EXPECT_EQ(a.add(make_frame(1, 3), t0).kind, Kind::pending);
  EXPECT_TRUE(a.expire(t0 + std::chrono::seconds(1)).empty());
  auto expired = a.expire(t0 + std::chrono::seconds(2));
  ASSERT_EQ(expired.size(), 1u);
  EXPECT_EQ(expired[0].kind, Kind::rejected);
  EXPECT_NE(expired[0].reason.find("incomplete: 2 of 3 frames arrived within 2 s"),
            std::string::npos)
      << expired[0].reason;
  EXPECT_EQ(a.pending(), 0u);
  EXPECT_EQ(a.pending_bytes(), 0u);
  // Within the timeout after the rejection, stragglers are dropped; afterwards a resend is new.
  EXPECT_EQ(a.add(make_frame(2, 3), t0 + std::chrono::seconds(3)).kind, Kind::ignored);
  a.expire(t0 + std::chrono::seconds(5));
  const auto t1 = t0 + std::chrono::seconds(5);
  EXPECT_EQ(a.add(make_frame(0, 3), t1).kind, Kind::pending);
  EXPECT_EQ(a.add(make_frame(1, 3), t1).kind, Kind::pending);
  EXPECT_EQ(a.add(make_frame(2, 3), t1).kind, Kind::complete);
}

TEST(IngestAssembler, TooManySweepsAtOnceAreRejectedUntilOthersComplete) {
  IngestParams limits;
  limits.max_pending_sweeps = 2;
  SweepAssembler a(limits);
  const auto t0 = SweepAssembler::Clock::now();
  EXPECT_EQ(a.add(make_frame(0, 2, 32, 24, "a"), t0).kind, Kind::pending);
  EXPECT_EQ(a.add(make_frame(0, 2, 32, 24, "b"), t0).kind, Kind::pending);
  const AssemblyEvent e = a.add(make_frame(0, 2, 32, 24, "c"), t0);
  EXPECT_EQ(e.kind, Kind::rejected);
  EXPECT_NE(e.reason.find("too many sweeps being assembled at once (limit 2)"), std::string::npos);
  EXPECT_EQ(a.add(make_frame(1, 2, 32, 24, "a"), t0).kind, Kind::complete);
  EXPECT_GT(a.pending_bytes(), 0u);
  EXPECT_EQ(a.add(make_frame(0, 2, 32, 24, "d"), t0).kind, Kind::pending);
}

TEST(IngestAssembler, PendingBytesCountWhatIsHeld) {
  SweepAssembler a(kLimits);
  const auto t0 = SweepAssembler::Clock::now();
  const FrameMessage f = make_frame(0, 3);
  a.add(f, t0);
  a.add(make_frame(1, 3), t0);
  EXPECT_EQ(a.pending_bytes(), 2 * f.payload_bytes());
  EXPECT_EQ(f.payload_bytes(), 32u * 24u * 2u + 32u * 24u * 3u);
}

}  // namespace
