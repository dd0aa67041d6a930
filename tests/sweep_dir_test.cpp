// The sweep directory format: round trips, foreign PCDs, and a clear error for every kind of
// bad input (the daemon's batch mode and every tool read sweeps through this reader).

#include "sim/sweep_dir.hpp"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

namespace fs = std::filesystem;
using metaroom::Frame;
using metaroom::GroundTruth;
using metaroom::Sweep;
using metaroom::SweepDirError;
using nlohmann::json;

namespace {

// Every directory a test makes is removed when the process ends.
struct Cleanup {
  std::vector<fs::path> dirs;
  ~Cleanup() {
    std::error_code ec;
    for (const fs::path& d : dirs) fs::remove_all(d, ec);
  }
};

fs::path fresh_dir(const std::string& name) {
  // Per process: ctest runs each test in its own process, possibly in parallel.
  const fs::path d = fs::temp_directory_path() /
                     ("metaroom_sweep_dir_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  static Cleanup cleanup;
  cleanup.dirs.push_back(d);
  return d;
}

Sweep random_sweep(int frames, int w, int h, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-3.0f, 3.0f);
  Sweep s;
  s.room = "room_x";
  s.robot = "robot_1";
  s.sweep_id = "sweep-42";
  s.start_ns = 1767571200000000000LL;
  for (int f = 0; f < frames; ++f) {
    Frame fr;
    fr.width = w;
    fr.height = h;
    fr.intrinsics.width = w;
    fr.intrinsics.height = h;
    fr.intrinsics.fx = 100.0 + f;
    fr.intrinsics.fy = 101.0;
    fr.intrinsics.cx = (w - 1) / 2.0;
    fr.intrinsics.cy = (h - 1) / 2.0;
    fr.stamp_ns = s.start_ns + f * 1000000000LL;
    fr.T_map_camera = Eigen::Isometry3d::Identity();
    fr.T_map_camera.linear() =
        Eigen::AngleAxisd(0.3 * f + 0.1, Eigen::Vector3d(1, 2, 3).normalized()).matrix();
    fr.T_map_camera.translation() = Eigen::Vector3d(1.0 * f, -2.0, 1.6);
    for (int i = 0; i < w * h; ++i) {
      const bool nan = (rng() % 7) == 0;
      const float q = std::numeric_limits<float>::quiet_NaN();
      fr.cloud_camera.xyz.push_back(nan ? Eigen::Vector3f(q, q, q)
                                        : Eigen::Vector3f(u(rng), u(rng), u(rng)));
      fr.cloud_camera.rgb.push_back(static_cast<std::uint32_t>(rng() & 0xFFFFFF));
      fr.cloud_camera.label.push_back(static_cast<std::uint32_t>(rng() % 5000));
    }
    if (f == 1) {
      metaroom::Detection d;
      d.class_name = "person";
      d.x_min = 1;
      d.y_min = 2;
      d.x_max = w - 1;
      d.y_max = h - 1;
      d.score = 0.75;
      fr.detections.push_back(d);
      metaroom::Odometry o;
      o.T_odom_base.translation() = Eigen::Vector3d(0.5, 0.25, 0);
      o.stamp_ns = fr.stamp_ns;
      fr.odometry = o;
    }
    s.frames.push_back(fr);
  }
  return s;
}

bool same_float(float a, float b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

json read_json(const fs::path& f) {
  std::ifstream in(f);
  return json::parse(in);
}
void write_json(const fs::path& f, const json& j) {
  std::ofstream out(f);
  out << j.dump(1);
}

// Writes a valid sweep, lets `edit` break sweep.json, and returns the reader's error message.
std::string error_after_edit(const std::string& name, const std::function<void(json&)>& edit) {
  const fs::path d = fresh_dir(name);
  metaroom::write_sweep_dir(d, random_sweep(2, 8, 6, 3));
  json j = read_json(d / "sweep.json");
  edit(j);
  write_json(d / "sweep.json", j);
  try {
    metaroom::read_sweep_dir(d);
  } catch (const SweepDirError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SweepDir, RoundTripKeepsEveryValueBitExact) {
  const fs::path d = fresh_dir("roundtrip");
  const Sweep in = random_sweep(3, 16, 12, 1);
  metaroom::write_sweep_dir(d, in);
  const Sweep out = metaroom::read_sweep_dir(d);
  EXPECT_EQ(out.room, in.room);
  EXPECT_EQ(out.robot, in.robot);
  EXPECT_EQ(out.sweep_id, in.sweep_id);
  EXPECT_EQ(out.start_ns, in.start_ns);
  ASSERT_EQ(out.frames.size(), in.frames.size());
  for (std::size_t f = 0; f < in.frames.size(); ++f) {
    const Frame& a = in.frames[f];
    const Frame& b = out.frames[f];
    EXPECT_EQ(b.width, a.width);
    EXPECT_EQ(b.height, a.height);
    EXPECT_EQ(b.stamp_ns, a.stamp_ns);
    EXPECT_EQ(b.intrinsics.fx, a.intrinsics.fx);
    EXPECT_EQ(b.intrinsics.cy, a.intrinsics.cy);
    EXPECT_TRUE(b.T_map_camera.matrix() == a.T_map_camera.matrix());
    ASSERT_EQ(b.cloud_camera.size(), a.cloud_camera.size());
    for (std::size_t i = 0; i < a.cloud_camera.size(); ++i) {
      for (int k = 0; k < 3; ++k)
        ASSERT_TRUE(same_float(a.cloud_camera.xyz[i][k], b.cloud_camera.xyz[i][k]));
      ASSERT_EQ(a.cloud_camera.rgb[i], b.cloud_camera.rgb[i]);
      ASSERT_EQ(a.cloud_camera.label[i], b.cloud_camera.label[i]);
    }
    ASSERT_EQ(b.detections.size(), a.detections.size());
    for (std::size_t k = 0; k < a.detections.size(); ++k) {
      EXPECT_EQ(b.detections[k].class_name, a.detections[k].class_name);
      EXPECT_EQ(b.detections[k].x_max, a.detections[k].x_max);
      EXPECT_EQ(b.detections[k].score, a.detections[k].score);
    }
    ASSERT_EQ(b.odometry.has_value(), a.odometry.has_value());
    if (a.odometry) {
      EXPECT_TRUE(b.odometry->T_odom_base.matrix() == a.odometry->T_odom_base.matrix());
      EXPECT_EQ(b.odometry->stamp_ns, a.odometry->stamp_ns);
    }
  }
}

TEST(SweepDir, WritingTwiceGivesIdenticalBytes) {
  const fs::path a = fresh_dir("bytes_a"), b = fresh_dir("bytes_b");
  metaroom::write_sweep_dir(a, random_sweep(2, 8, 4, 9));
  metaroom::write_sweep_dir(b, random_sweep(2, 8, 4, 9));
  for (const char* f : {"sweep.json", "frame_000.pcd", "frame_001.pcd"}) {
    std::ifstream fa(a / f, std::ios::binary), fb(b / f, std::ios::binary);
    std::stringstream sa, sb;
    sa << fa.rdbuf();
    sb << fb.rdbuf();
    EXPECT_EQ(sa.str(), sb.str()) << f;
  }
}

TEST(SweepDir, OurPcdsAreReadableByPcl) {
  const fs::path d = fresh_dir("pcl_reads");
  const Sweep s = random_sweep(1, 10, 5, 4);
  metaroom::write_sweep_dir(d, s);
  pcl::PointCloud<pcl::PointXYZRGBL> cloud;
  ASSERT_EQ(pcl::io::loadPCDFile((d / "frame_000.pcd").string(), cloud), 0);
  EXPECT_EQ(cloud.width, 10u);
  EXPECT_EQ(cloud.height, 5u);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_TRUE(same_float(cloud[i].x, s.frames[0].cloud_camera.xyz[i].x()));
    EXPECT_EQ(cloud[i].rgba & 0xFFFFFFu, s.frames[0].cloud_camera.rgb[i]);
    EXPECT_EQ(cloud[i].label, s.frames[0].cloud_camera.label[i]);
  }
}

TEST(SweepDir, ReadsPcdWithXyzRgbAndNoLabel) {
  const fs::path d = fresh_dir("xyzrgb");
  pcl::PointCloud<pcl::PointXYZRGB> c(4, 3);
  for (std::size_t i = 0; i < c.size(); ++i) {
    c[i].x = static_cast<float>(i);
    c[i].y = 1.0f;
    c[i].z = 2.0f;
    c[i].r = static_cast<std::uint8_t>(10 * i);
    c[i].g = 20;
    c[i].b = 30;
  }
  ASSERT_EQ(pcl::io::savePCDFileBinaryCompressed((d / "f.pcd").string(), c), 0);
  const metaroom::PcdCloud p = metaroom::read_pcd(d / "f.pcd");
  EXPECT_EQ(p.width, 4);
  EXPECT_EQ(p.height, 3);
  ASSERT_TRUE(p.cloud.has_rgb());
  EXPECT_FALSE(p.cloud.has_label());
  for (std::size_t i = 0; i < c.size(); ++i) {
    EXPECT_EQ(p.cloud.xyz[i].x(), static_cast<float>(i));
    EXPECT_EQ(p.cloud.rgb[i], (static_cast<std::uint32_t>(10 * i) << 16) | (20u << 8) | 30u);
  }
}

TEST(SweepDir, ReadsARealKinectFrameAsASweep) {
  const fs::path real = fs::path(METAROOM_REAL_DATA_DIR) / "kinect_desk" / "capture0001.pcd";
  if (!fs::exists(real)) GTEST_SKIP() << "no real data at " << real;
  const fs::path d = fresh_dir("kinect");
  fs::copy_file(real, d / "capture0001.pcd");
  json j{{"room", "desk"},
         {"robot", "handheld"},
         {"sweep_id", "k1"},
         {"start_ns", 0},
         {"frames",
          {{{"file", "capture0001.pcd"},
            {"stamp_ns", 0},
            {"T_map_camera", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}},
            {"intrinsics",
             {{"fx", 525.0},
              {"fy", 525.0},
              {"cx", 319.5},
              {"cy", 239.5},
              {"width", 640},
              {"height", 480}}}}}}};
  write_json(d / "sweep.json", j);
  const Sweep s = metaroom::read_sweep_dir(d);
  ASSERT_EQ(s.frames.size(), 1u);
  EXPECT_EQ(s.frames[0].cloud_camera.size(), 640u * 480u);
  std::size_t finite = 0;
  for (const auto& p : s.frames[0].cloud_camera.xyz) finite += p.allFinite() ? 1 : 0;
  EXPECT_GT(finite, 200000u);  // the README says about 245k finite points
  EXPECT_FALSE(s.frames[0].cloud_camera.has_label());
}

TEST(SweepDir, ReadsARealRgbaFrame) {
  const fs::path real = fs::path(METAROOM_REAL_DATA_DIR) / "five_people.pcd";
  if (!fs::exists(real)) GTEST_SKIP() << "no real data at " << real;
  const metaroom::PcdCloud p = metaroom::read_pcd(real);
  EXPECT_EQ(p.width, 640);
  EXPECT_EQ(p.height, 480);
  ASSERT_TRUE(p.cloud.has_rgb());
  std::size_t finite = 0, coloured = 0;
  for (std::size_t i = 0; i < p.cloud.size(); ++i) {
    if (!p.cloud.xyz[i].allFinite()) continue;
    ++finite;
    coloured += p.cloud.rgb[i] != 0 ? 1 : 0;
  }
  EXPECT_EQ(finite, 239075u);  // the README's count
  EXPECT_GT(coloured, finite / 2);
}

TEST(SweepDir, MissingDirectoryOrSweepJsonIsAClearError) {
  try {
    metaroom::read_sweep_dir("/nonexistent/metaroom/sweep");
    FAIL();
  } catch (const SweepDirError& e) {
    EXPECT_NE(std::string(e.what()).find("not a directory"), std::string::npos);
  }
  const fs::path d = fresh_dir("empty");
  try {
    metaroom::read_sweep_dir(d);
    FAIL();
  } catch (const SweepDirError& e) {
    EXPECT_NE(std::string(e.what()).find("sweep.json: cannot open (no such file)"),
              std::string::npos)
        << e.what();
  }
}

TEST(SweepDir, MalformedJsonIsAClearError) {
  const fs::path d = fresh_dir("malformed");
  metaroom::write_sweep_dir(d, random_sweep(1, 4, 4, 2));
  std::ofstream(d / "sweep.json") << "{\"room\": \"a\", ";
  try {
    metaroom::read_sweep_dir(d);
    FAIL();
  } catch (const SweepDirError& e) {
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos) << e.what();
  }
}

TEST(SweepDir, EveryBadFieldIsNamedInTheError) {
  struct Case {
    const char* name;
    std::function<void(json&)> edit;
    const char* expect;
  };
  const std::vector<Case> cases = {
      {"no_room", [](json& j) { j.erase("room"); }, "room: missing"},
      {"room_type", [](json& j) { j["room"] = 5; }, "room: expected a string"},
      {"no_frames", [](json& j) { j.erase("frames"); }, "frames: missing"},
      {"empty_frames", [](json& j) { j["frames"] = json::array(); }, "at least one frame"},
      {"start_type", [](json& j) { j["start_ns"] = "soon"; }, "start_ns: expected an integer"},
      {"short_T",
       [](json& j) {
         j["frames"][0]["T_map_camera"] = {1, 0, 0};
       },
       "frames[0].T_map_camera: expected an array of 16 numbers"},
      {"nonrigid_T",
       [](json& j) {
         j["frames"][1]["T_map_camera"] = {2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
       },
       "frames[1].T_map_camera: not a rigid transform"},
      {"last_row",
       [](json& j) {
         j["frames"][0]["T_map_camera"] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1};
       },
       "last row must be 0 0 0 1"},
      {"fx_zero", [](json& j) { j["frames"][0]["intrinsics"]["fx"] = 0.0; },
       "fx and fy must be positive"},
      {"size_mismatch", [](json& j) { j["frames"][0]["intrinsics"]["width"] = 9; },
       "but intrinsics say 9x6"},
      {"no_file", [](json& j) { j["frames"][1]["file"] = "frame_777.pcd"; },
       "frame_777.pcd: no such file"},
      {"escape", [](json& j) { j["frames"][1]["file"] = "../x.pcd"; }, "plain file name"},
      {"det_outside",
       [](json& j) {
         j["frames"][0]["detections"] = {{{"class", "chair"},
                                          {"x_min", 0},
                                          {"y_min", 0},
                                          {"x_max", 8},
                                          {"y_max", 2},
                                          {"score", 0.5}}};
       },
       "frames[0].detections[0]: box lies outside the image"},
      {"det_score",
       [](json& j) {
         j["frames"][0]["detections"] = {{{"class", "chair"},
                                          {"x_min", 0},
                                          {"y_min", 0},
                                          {"x_max", 3},
                                          {"y_max", 2},
                                          {"score", 1.5}}};
       },
       "score: must be in [0, 1]"},
      {"odo",
       [](json& j) {
         j["frames"][0]["odometry"] = {{"stamp_ns", 1}};
       },
       "frames[0].odometry.T_odom_base: missing"},
  };
  for (const Case& c : cases) {
    const std::string msg = error_after_edit(c.name, c.edit);
    EXPECT_NE(msg.find(c.expect), std::string::npos) << c.name << ": got \"" << msg << "\"";
    EXPECT_NE(msg.find("sweep.json"), std::string::npos) << c.name << ": " << msg;
  }
}

TEST(SweepDir, TruncatedOrForeignPcdIsAClearError) {
  const fs::path d = fresh_dir("truncated");
  metaroom::write_sweep_dir(d, random_sweep(1, 8, 6, 5));
  const auto size = fs::file_size(d / "frame_000.pcd");
  fs::resize_file(d / "frame_000.pcd", size - 100);
  EXPECT_THROW(metaroom::read_sweep_dir(d), SweepDirError);
  std::ofstream(d / "frame_000.pcd") << "this is not a point cloud\n";
  EXPECT_THROW(metaroom::read_sweep_dir(d), SweepDirError);
  // A PCD without z.
  std::ofstream(d / "frame_000.pcd")
      << "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 8\nHEIGHT 6\n"
         "VIEWPOINT 0 0 0 1 0 0 0\nPOINTS 48\nDATA ascii\n";
  for (int i = 0; i < 48; ++i) std::ofstream(d / "frame_000.pcd", std::ios::app) << "1 2\n";
  try {
    metaroom::read_sweep_dir(d);
    FAIL();
  } catch (const SweepDirError& e) {
    EXPECT_NE(std::string(e.what()).find("lacks field x, y or z"), std::string::npos) << e.what();
  }
}

TEST(SweepDir, WriterRejectsCloudsOfTheWrongSize) {
  Sweep s = random_sweep(1, 8, 6, 6);
  s.frames[0].cloud_camera.xyz.pop_back();
  EXPECT_THROW(metaroom::write_sweep_dir(fresh_dir("wrong_size"), s), SweepDirError);
}

TEST(GroundTruthFile, RoundTripAndBadClass) {
  const fs::path d = fresh_dir("gt");
  GroundTruth gt;
  gt.scenario = "office-week";
  gt.seed = 7;
  gt.room = "office_a";
  gt.sweep_id = "office_a-003";
  gt.observation = 3;
  gt.T_map_base.translation() = Eigen::Vector3d(1, 2, 0);
  metaroom::GtFrame f;
  f.file = "frame_000.pcd";
  f.detection_ids = {5, 9};
  gt.frames.push_back(f);
  metaroom::GtObject o;
  o.id = 5;
  o.kind = "chair";
  o.cls = metaroom::ObjectClass::SemiDynamic;
  o.present = true;
  o.moved = true;
  o.moves_so_far = 2;
  o.box_size = Eigen::Vector3d(0.5, 0.5, 0.9);
  metaroom::GtPart p;
  p.shape = metaroom::Shape::Cylinder;
  p.size = Eigen::Vector3d(0.1, 0.1, 0.4);
  o.parts.push_back(p);
  gt.objects.push_back(o);
  gt.anomalies.push_back({"out_of_place", 5, "office_a", 3, "chair where it never is"});
  metaroom::write_ground_truth(d, gt);
  const GroundTruth r = metaroom::read_ground_truth(d);
  EXPECT_EQ(r.scenario, gt.scenario);
  EXPECT_EQ(r.seed, 7u);
  EXPECT_EQ(r.frames[0].detection_ids, f.detection_ids);
  ASSERT_EQ(r.objects.size(), 1u);
  EXPECT_EQ(r.objects[0].cls, metaroom::ObjectClass::SemiDynamic);
  EXPECT_TRUE(r.objects[0].moved);
  EXPECT_EQ(r.objects[0].moves_so_far, 2);
  EXPECT_EQ(r.objects[0].parts[0].shape, metaroom::Shape::Cylinder);
  ASSERT_EQ(r.anomalies.size(), 1u);
  EXPECT_EQ(r.anomalies[0].type, "out_of_place");
  ASSERT_NE(r.find(5), nullptr);
  EXPECT_EQ(r.find(6), nullptr);

  json j = read_json(d / "gt.json");
  j["objects"][0]["class"] = "furniture";
  write_json(d / "gt.json", j);
  try {
    metaroom::read_ground_truth(d);
    FAIL();
  } catch (const SweepDirError& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0].class: unknown class \"furniture\""),
              std::string::npos)
        << e.what();
  }
  j["objects"][0]["class"] = "static";
  j["objects"].push_back(j["objects"][0]);
  write_json(d / "gt.json", j);
  EXPECT_THROW(metaroom::read_ground_truth(d), SweepDirError);  // duplicate id
}

TEST(SweepDir, ListsDatasetSweepsInRoomThenIndexOrder) {
  const fs::path root = fresh_dir("dataset");
  for (const char* p : {"b/001_b-001", "a/000_a-000", "b/000_b-000", "a/002_a-002"}) {
    metaroom::write_sweep_dir(root / p, random_sweep(1, 2, 2, 1));
  }
  fs::create_directories(root / "a" / "003_incomplete");  // no sweep.json: not listed
  const auto dirs = metaroom::list_sweep_dirs(root);
  std::vector<std::string> names;
  for (const auto& d : dirs)
    names.push_back(d.parent_path().filename().string() + "/" + d.filename().string());
  EXPECT_EQ(names,
            (std::vector<std::string>{"a/000_a-000", "a/002_a-002", "b/000_b-000", "b/001_b-001"}));
  EXPECT_THROW(metaroom::list_sweep_dirs(root / "nope"), SweepDirError);
}
