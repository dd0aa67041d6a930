// Cloud codec, frame codec and quantized point sets: round trips against the input rounded to
// the quantum (brute force), real scans, and corrupt / truncated / fuzzed blobs.
#include "core/pcl_adapters.hpp"
#include "storage/cloud_codec.hpp"
#include "storage/frame_codec.hpp"
#include "storage/point_set.hpp"
#include "storage/schema.hpp"

#include <gtest/gtest.h>
#include <pcl/io/pcd_io.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <tuple>

namespace {

using metaroom::PointCloud;
using namespace metaroom::storage;

PointCloud random_cloud(std::size_t n, std::uint32_t seed, bool rgb, bool label, float extent = 8) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-extent / 2, extent / 2);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.xyz.emplace_back(u(rng), u(rng), u(rng) * 0.4f + 1.0f);
    if (rgb) c.rgb.push_back(rng() & 0xffffffu);
    if (label) c.label.push_back(rng() % 7u);
  }
  c.sensor_origin = Eigen::Vector3f(0.5f, -0.25f, 1.2f);
  return c;
}

using Key = std::tuple<std::int64_t, std::int64_t, std::int64_t, std::uint32_t, std::uint32_t>;

// The multiset of (quantized position, rgb, label): what the codec promises to keep.
std::multiset<Key> quantized(const PointCloud& c, double q) {
  // Rounding rule of the codec: the nearest quantum, ties to even (std::nearbyint).
  const double inv = 1.0 / q;
  auto r = [inv](float v) {
    return static_cast<std::int64_t>(std::nearbyint(static_cast<double>(v) * inv));
  };
  std::multiset<Key> s;
  for (std::size_t i = 0; i < c.size(); ++i) {
    s.emplace(r(c.xyz[i].x()), r(c.xyz[i].y()), r(c.xyz[i].z()), c.has_rgb() ? c.rgb[i] : 0u,
              c.has_label() ? c.label[i] : 0u);
  }
  return s;
}

// The codec's checksum rule (docs/storage.md): CRC-32 (zlib) over header bytes [0, 60) and the
// payload that follows the 64-byte header.
std::uint32_t header_and_payload_crc(const std::vector<std::uint8_t>& b) {
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32_z(crc, b.data(), 60);
  crc = crc32_z(crc, b.data() + 64, b.size() - 64);
  return static_cast<std::uint32_t>(crc);
}

PointCloud load_pcd(const std::string& name) {
  pcl::PointCloud<pcl::PointXYZ> pc;
  const std::string path = std::string(METAROOM_REAL_DATA_DIR) + "/" + name;
  if (pcl::io::loadPCDFile(path, pc) != 0) return PointCloud{};
  return metaroom::finite_only(metaroom::from_pcl(pc));
}

TEST(CloudCodec, RandomCloudsRoundTripExactlyAtTheQuantum) {
  for (std::uint32_t seed = 1; seed <= 6; ++seed) {
    const bool rgb = seed % 2 == 0;
    const bool label = seed % 3 == 0;
    const PointCloud c = random_cloud(20000 + seed * 777, seed, rgb, label);
    const auto blob = encode_cloud(c);
    const PointCloud d = decode_cloud(blob);
    ASSERT_EQ(d.size(), c.size());
    EXPECT_EQ(d.has_rgb(), rgb);
    EXPECT_EQ(d.has_label(), label);
    EXPECT_EQ(quantized(d, 0.001), quantized(c, 0.001)) << "seed " << seed;
    EXPECT_EQ(d.sensor_origin, c.sensor_origin);
    for (std::size_t i = 0; i < c.size(); ++i) {
      // Every decoded coordinate is within half a quantum of some input point: checked through
      // the multiset above; here the float value itself must sit on the quantum grid.
      for (int a = 0; a < 3; ++a) {
        const double v = static_cast<double>(d.xyz[i][a]) / 0.001;
        ASSERT_NEAR(v, std::nearbyint(v), 1e-3);
      }
    }
  }
}

TEST(CloudCodec, ReencodingADecodedCloudIsBitExact) {
  const PointCloud c = random_cloud(5000, 42, true, true);
  const auto blob = encode_cloud(c);
  const auto again = encode_cloud(decode_cloud(blob));
  EXPECT_EQ(again, blob);
}

TEST(CloudCodec, CoarserQuantumAndDuplicatesAreKept) {
  PointCloud c = random_cloud(3000, 7, true, false);
  c.xyz.push_back(c.xyz[0]);
  c.rgb.push_back(c.rgb[0]);
  CloudCodecParams p;
  p.quantum = 0.01;
  const PointCloud d = decode_cloud(encode_cloud(c, p));
  EXPECT_EQ(quantized(d, 0.01), quantized(c, 0.01));
  EXPECT_DOUBLE_EQ(peek_cloud(encode_cloud(c, p).data(), encode_cloud(c, p).size()).quantum, 0.01);
}

TEST(CloudCodec, EmptyAndSinglePointClouds) {
  PointCloud empty;
  EXPECT_EQ(decode_cloud(encode_cloud(empty)).size(), 0u);
  PointCloud one;
  one.xyz.emplace_back(-3.2f, 100.5f, 0.0f);
  const PointCloud d = decode_cloud(encode_cloud(one));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d.xyz[0].x(), -3.2f, 5e-4);
  EXPECT_NEAR(d.xyz[0].y(), 100.5f, 5e-4);
}

TEST(CloudCodec, RealScanRoundTripsExactlyAndIsSmall) {
  const PointCloud c = load_pcd("room_scan1.pcd");
  ASSERT_GT(c.size(), 100000u) << "real scan missing: " << METAROOM_REAL_DATA_DIR;
  const auto blob = encode_cloud(c);
  const PointCloud d = decode_cloud(blob);
  EXPECT_EQ(quantized(d, 0.001), quantized(c, 0.001));
  // Raw xyz floats are 12 bytes a point; the codec must do far better (bench compares to PCD).
  EXPECT_LT(static_cast<double>(blob.size()) / static_cast<double>(c.size()), 6.0);
}

TEST(CloudCodec, BadInputIsRejectedWithAClearError) {
  PointCloud nan = random_cloud(10, 1, false, false);
  nan.xyz[3].y() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(encode_cloud(nan), CodecError);
  PointCloud bad_channels = random_cloud(10, 1, true, false);
  bad_channels.rgb.pop_back();
  EXPECT_THROW(encode_cloud(bad_channels), CodecError);
  CloudCodecParams zero;
  zero.quantum = 0;
  EXPECT_THROW(encode_cloud(random_cloud(10, 1, false, false), zero), CodecError);
  PointCloud huge;
  huge.xyz = {{0, 0, 0}, {3000.0f, 0, 0}};  // 3 km at 1 mm exceeds 2^21 quanta
  try {
    encode_cloud(huge);
    FAIL() << "expected CodecError";
  } catch (const CodecError& e) {
    EXPECT_NE(std::string(e.what()).find("extent"), std::string::npos);
  }
}

TEST(CloudCodec, EveryTruncationIsRejected) {
  const auto blob = encode_cloud(random_cloud(2000, 3, true, true));
  for (std::size_t n = 0; n < blob.size(); n += (n < 100 ? 1 : 37)) {
    EXPECT_THROW(decode_cloud(blob.data(), n), CodecError) << "length " << n;
  }
  auto padded = blob;
  padded.push_back(0);
  EXPECT_THROW(decode_cloud(padded), CodecError);
  EXPECT_THROW(decode_cloud(nullptr, 0), CodecError);
}

TEST(CloudCodec, EveryFlippedByteIsDetectedByTheChecksum) {
  const auto blob = encode_cloud(random_cloud(1000, 5, true, false));
  std::mt19937 rng(11);
  for (std::size_t i = 0; i < blob.size(); ++i) {
    auto bad = blob;
    bad[i] = static_cast<std::uint8_t>(bad[i] ^ (1u + rng() % 255u));
    EXPECT_THROW(decode_cloud(bad), CodecError) << "byte " << i;
  }
}

// Fuzzing past the checksum: random payload damage with the CRC recomputed, so the decoder's
// own validation (sizes, zstd, varints) is what must hold. Outcome: a clean CodecError or a
// cloud of the advertised size; never a crash or an out-of-bounds read.
TEST(CloudCodec, FuzzedPayloadsWithValidChecksumsNeverCrash) {
  const auto blob = encode_cloud(random_cloud(3000, 9, true, true));
  std::mt19937 rng(2024);
  int rejected = 0;
  for (int iter = 0; iter < 3000; ++iter) {
    auto bad = blob;
    const int edits = 1 + static_cast<int>(rng() % 8);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % bad.size();
      if (at >= 60 && at < 64) continue;  // leave the CRC field; it is recomputed below
      bad[at] = static_cast<std::uint8_t>(rng());
    }
    const std::uint32_t crc = header_and_payload_crc(bad);
    std::memcpy(bad.data() + 60, &crc, 4);
    try {
      const PointCloud d = decode_cloud(bad);
      EXPECT_EQ(d.size(), peek_cloud(bad.data(), bad.size()).count);
    } catch (const CodecError&) {
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 0);
}

TEST(FrameCodec, OrganizedFramesKeepNoReturnPixelsAndColour) {
  const int w = 64;
  const int h = 48;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> depth(0.5f, 4.0f);
  PointCloud f;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (rng() % 5 == 0) {
        f.xyz.emplace_back(nan, nan, nan);
      } else {
        const float z = depth(rng);
        f.xyz.emplace_back((static_cast<float>(u) - 31.5f) * z / 525.f,
                           (static_cast<float>(v) - 23.5f) * z / 525.f, z);
      }
      f.rgb.push_back(rng() & 0xffffffu);
    }
  }
  const auto blob = encode_frame(f, w, h);
  const DecodedFrame d = decode_frame(blob);
  ASSERT_EQ(d.width, w);
  ASSERT_EQ(d.height, h);
  ASSERT_EQ(d.cloud.size(), f.size());
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (!std::isfinite(f.xyz[i].z())) {
      EXPECT_TRUE(std::isnan(d.cloud.xyz[i].x()) && std::isnan(d.cloud.xyz[i].z())) << i;
    } else {
      EXPECT_LE((d.cloud.xyz[i] - f.xyz[i]).cwiseAbs().maxCoeff(), 0.00005f + 1e-6f) << i;
    }
    EXPECT_EQ(d.cloud.rgb[i], f.rgb[i]);
  }
}

TEST(FrameCodec, WrongSizesAndCorruptBlobsAreRejected) {
  PointCloud f = random_cloud(12, 1, false, false);
  EXPECT_THROW(encode_frame(f, 4, 4), CodecError);
  EXPECT_THROW(encode_frame(f, 0, 12), CodecError);
  const auto blob = encode_frame(f, 4, 3);
  for (std::size_t n = 0; n < blob.size(); ++n) {
    EXPECT_THROW(decode_frame(blob.data(), n), CodecError);
  }
  for (std::size_t i = 0; i < blob.size(); ++i) {
    auto bad = blob;
    bad[i] ^= 0x5a;
    EXPECT_THROW(decode_frame(bad), CodecError) << "byte " << i;
  }
}

// Point sets: diff and apply against a brute-force std::map model of "the version as a set".
TEST(PointSet, DiffAndApplyMatchBruteForceOverAChain) {
  const double q = 0.001;
  std::mt19937 rng(17);
  PointCloud cur = random_cloud(4000, 1, true, false, 2.0f);
  const PointSet base = to_point_set(cur, q);
  PointSet prev = base;
  std::vector<SetDelta> chain;
  for (int step = 0; step < 10; ++step) {
    PointCloud next;
    for (std::size_t i = 0; i < cur.size(); ++i) {
      const auto r = rng() % 100;
      if (r < 5) continue;  // removed
      next.xyz.push_back(cur.xyz[i]);
      next.rgb.push_back(r < 8 ? (cur.rgb[i] ^ 0x10101u) : cur.rgb[i]);  // some recoloured
    }
    const PointCloud extra =
        random_cloud(200, 100 + static_cast<std::uint32_t>(step), true, false, 2.0f);
    metaroom::append(next, extra);
    const PointSet after = to_point_set(next, q);
    const SetDelta d = diff_sets(prev, after);
    // Brute force: keys and colours of `after` equal those of prev minus removed plus added.
    std::map<std::uint64_t, std::uint32_t> model;
    for (const auto& p : prev.points) model[p.key] = p.rgb;
    for (const auto& p : d.removed.points) ASSERT_EQ(model.erase(p.key), 1u);
    for (const auto& p : d.added.points) ASSERT_TRUE(model.emplace(p.key, p.rgb).second);
    ASSERT_EQ(model.size(), after.size());
    for (const auto& p : after.points) ASSERT_EQ(model.at(p.key), p.rgb);
    chain.push_back(d);
    EXPECT_EQ(apply_chain(base, chain).points, after.points) << "step " << step;
    prev = after;
    cur = next;
  }
}

TEST(PointSet, RejectsPointsBeyondTheMapExtentAndNonFinitePoints) {
  PointCloud far;
  far.xyz = {{2000.0f, 0, 0}};
  EXPECT_THROW(to_point_set(far, 0.001), StoreError);
  PointCloud nan;
  nan.xyz = {{0, std::numeric_limits<float>::infinity(), 0}};
  EXPECT_THROW(to_point_set(nan, 0.001), StoreError);
}

}  // namespace
