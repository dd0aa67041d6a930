#include "core/surface.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>
#include <string>
#include <vector>

namespace {

using metaroom::PointCloud;
using metaroom::project_onto_local_planes;
using metaroom::SurfaceProjectionParams;

/// A 1 m x 1 m wall at x = 4 sampled every 1 cm in y and z, with depth noise of `sigma` along x
/// (a far wall's band: 5-7 mm at 3-5 m), and every sample copied so it is its own reference.
PointCloud noisy_wall(double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0.f, static_cast<float>(sigma));
  PointCloud c;
  for (int iy = 0; iy < 100; ++iy)
    for (int iz = 0; iz < 100; ++iz)
      c.xyz.emplace_back(4.f + noise(rng), 0.01f * iy, 1.f + 0.01f * iz);
  return c;
}

/// The parameters measured on office-week (BENCHMARKS.md issue 4, session 7 (cons)).
SurfaceProjectionParams measured() {
  SurfaceProjectionParams p;
  p.radius = 0.04;
  p.max_curvature = 0.08;
  return p;
}

std::vector<std::size_t> all(const PointCloud& c) {
  std::vector<std::size_t> v(c.size());
  std::iota(v.begin(), v.end(), std::size_t{0});
  return v;
}

// The published meta-room and the update denoise a cloud in place: the planes must still be
// those of the cloud as given, the same result as projecting a copy against the original.
TEST(Surface, ProjectingACloudInPlaceGivesTheSameResultAsProjectingACopy) {
  const PointCloud raw = noisy_wall(0.006, 11);
  PointCloud copy = raw;
  const auto a = project_onto_local_planes(raw, copy, all(raw), measured());
  PointCloud in_place = raw;
  const auto b = project_onto_local_planes(in_place, in_place, all(raw), measured());
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_GT(a.projected, raw.size() / 2);
  EXPECT_EQ(a.projected, b.projected);
  ASSERT_EQ(copy.size(), in_place.size());
  for (std::size_t i = 0; i < copy.size(); ++i) ASSERT_EQ(copy.xyz[i], in_place.xyz[i]) << i;
}

TEST(Surface, NoisyPlaneSamplesEndWithinTwoMillimetresOfTheTruePlane) {
  const PointCloud raw = noisy_wall(0.006, 7);
  PointCloud out = raw;
  const auto r = project_onto_local_planes(raw, out, all(raw), measured());
  ASSERT_TRUE(r.ok) << r.failure;
  double before = 0, after = 0;
  std::size_t interior = 0, within_2mm = 0;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    // Away from the patch's border (a half disc fits a plane too, but with half the points).
    const Eigen::Vector3f& p = raw.xyz[i];
    if (p.y() < 0.04f || p.y() > 0.95f || p.z() < 1.04f || p.z() > 1.95f) continue;
    ++interior;
    const double e = std::abs(out.xyz[i].x() - 4.f);
    before += std::abs(p.x() - 4.f);
    after += e;
    within_2mm += e < 0.002;
    // A projection moves along the fitted normal, close to x: the point stays where it was on
    // the wall (the normal's tilt, ~0.05 rad, times the move).
    EXPECT_NEAR(out.xyz[i].y(), p.y(), 5e-3);
    EXPECT_NEAR(out.xyz[i].z(), p.z(), 5e-3);
  }
  before /= static_cast<double>(interior);
  after /= static_cast<double>(interior);
  EXPECT_GT(before, 0.004);  // sigma 6 mm: mean |noise| 4.8 mm
  EXPECT_LT(after, 0.0015);  // ~50 neighbours in 4 cm: sigma / sqrt(50) = 0.85 mm
  EXPECT_GT(within_2mm, interior * 90 / 100);
  EXPECT_GT(r.projected, raw.size() * 95 / 100);
  EXPECT_EQ(r.projected + r.edge + r.sparse + r.far, raw.size());
}

TEST(Surface, ACornerBetweenTwoWallsIsLeftAloneAndItsWallsAreFlattened) {
  // Two noise-free walls meeting at a right angle along the z axis (x = 0 and y = 0, 1 m wide),
  // with a 4 mm offset on alternate samples to be removed away from the corner.
  PointCloud c;
  for (int i = 0; i < 100; ++i)
    for (int k = 0; k < 100; ++k) {
      const float bump = ((i + k) % 2) ? 0.004f : -0.004f;
      c.xyz.emplace_back(bump, 0.01f * i + 0.005f, 0.01f * k);  // wall x = 0
      c.xyz.emplace_back(0.01f * i + 0.005f, bump, 0.01f * k);  // wall y = 0
    }
  PointCloud out = c;
  const auto r = project_onto_local_planes(c, out, all(c), measured());
  ASSERT_TRUE(r.ok) << r.failure;
  EXPECT_GT(r.edge, 0u);
  std::size_t corner = 0, corner_kept = 0, near = 0, near_rounded = 0, flat = 0, flat_on_plane = 0;
  // Distance to the true surface: the nearer of the two walls.
  auto error = [](const Eigen::Vector3f& x) { return std::min(std::abs(x.x()), std::abs(x.y())); };
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f& p = c.xyz[i];
    const float along = std::max(p.x(), p.y());  // distance from the corner along its wall
    if (p.z() < 0.05f || p.z() > 0.94f) continue;
    if (along < 0.01f) {  // at the corner: half of each wall in the neighbourhood
      ++corner;
      corner_kept += (out.xyz[i] - p).norm() < 1e-6f;
    }
    if (along < 0.045f) {  // within the radius of the corner: no point pulled off both walls
      ++near;
      near_rounded += error(out.xyz[i]) > error(p) + 0.001f;
    } else if (along < 0.94f) {  // one wall's plane only
      ++flat;
      const float off = p.x() < p.y() ? out.xyz[i].x() : out.xyz[i].y();
      flat_on_plane += std::abs(off) < 0.001f;
    }
  }
  ASSERT_GT(corner, 0u);
  EXPECT_EQ(corner_kept, corner);                // the edge is left alone
  EXPECT_EQ(near_rounded, 0u) << "of " << near;  // and not rounded
  EXPECT_EQ(flat_on_plane, flat);                // +-4 mm flattened to within 1 mm
}

TEST(Surface, TheResultDoesNotDependOnTheOrderOfThePointsToProject) {
  const PointCloud raw = noisy_wall(0.005, 11);
  std::vector<std::size_t> which = all(raw);
  which.resize(raw.size() / 2);
  PointCloud a = raw, b = raw;
  ASSERT_TRUE(project_onto_local_planes(raw, a, which, measured()).ok);
  std::mt19937 rng(3);
  std::shuffle(which.begin(), which.end(), rng);
  ASSERT_TRUE(project_onto_local_planes(raw, b, which, measured()).ok);
  for (std::size_t i = 0; i < raw.size(); ++i) EXPECT_EQ(a.xyz[i], b.xyz[i]) << i;
  // The other half is untouched.
  for (std::size_t i = raw.size() / 2; i < raw.size(); ++i) EXPECT_EQ(a.xyz[i], raw.xyz[i]);
}

TEST(Surface, IsolatedPointsAndBadParametersAreReportedNotMoved) {
  PointCloud c;
  c.xyz = {{0.f, 0.f, 0.f}, {1.f, 0.f, 0.f}, {0.f, 1.f, 0.f}};
  PointCloud out = c;
  auto r = project_onto_local_planes(c, out, all(c), measured());
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.sparse, 3u);
  EXPECT_EQ(r.projected, 0u);
  EXPECT_EQ(out.xyz, c.xyz);
  SurfaceProjectionParams bad;
  bad.radius = 0.0;
  r = project_onto_local_planes(c, out, all(c), bad);
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.failure.empty());
  r = project_onto_local_planes(c, out, {5}, measured());
  EXPECT_FALSE(r.ok);
  EXPECT_FALSE(r.failure.empty());
}

TEST(Surface, BridgesFillTheRowsOfASparseFloorAtTheFillSpacingAndNoFartherThanTheLength) {
  // A far floor as one view samples it at a grazing angle: rows 4.5 cm apart (along the range),
  // 1.25 cm between samples in a row; and one lone sample 10 cm beyond the last row. Bridged at
  // 8 mm with 5 cm: every point of the floor between the rows has a sample or a bridge point
  // within 8 mm (brute force on a 2 mm grid), none lies off the floor, none beyond the rows,
  // and no two bridge points share an 8 mm cube.
  PointCloud floor;
  for (int row = 0; row < 5; ++row)
    for (int k = 0; k < 40; ++k) floor.xyz.emplace_back(0.0125f * k, 0.045f * row, 0.f);
  floor.xyz.emplace_back(0.25f, 0.28f, 0.f);  // 10 cm past the last row: no partner
  floor.label.assign(floor.size(), 1);
  const PointCloud b = metaroom::bridge_samples(floor, 0.05, 0.008, 8);
  ASSERT_FALSE(b.empty());
  EXPECT_EQ(b.label.size(), b.size());
  PointCloud all = floor;
  for (std::size_t i = 0; i < b.size(); ++i) {
    EXPECT_NEAR(b.xyz[i].z(), 0.f, 1e-6f);
    EXPECT_LE(b.xyz[i].y(), 0.18f + 1e-4f);  // between the rows, not toward the lone sample
    all.push_from(b, i);
  }
  std::size_t far = 0, checked = 0;
  for (float x = 0.01f; x < 0.48f; x += 0.002f)
    for (float y = 0.f; y <= 0.18f; y += 0.002f) {
      const Eigen::Vector3f q(x, y, 0.f);
      float best = 1.f;
      for (const Eigen::Vector3f& p : all.xyz) best = std::min(best, (p - q).norm());
      far += best > 0.008f;
      ++checked;
    }
  EXPECT_EQ(far, 0u) << "of " << checked;
  std::vector<std::array<long, 3>> cubes;
  for (const Eigen::Vector3f& p : b.xyz)
    cubes.push_back({std::lround(std::floor(p.x() / 0.008f)),
                     std::lround(std::floor(p.y() / 0.008f)),
                     std::lround(std::floor(p.z() / 0.008f))});
  std::sort(cubes.begin(), cubes.end());
  EXPECT_EQ(std::adjacent_find(cubes.begin(), cubes.end()), cubes.end());
  // Without a partner within the length, nothing is bridged; bad parameters give nothing.
  PointCloud two;
  two.xyz = {Eigen::Vector3f(0.f, 0.f, 0.f), Eigen::Vector3f(0.f, 0.064f, 0.f)};
  EXPECT_TRUE(metaroom::bridge_samples(two, 0.05, 0.008, 8).empty());
  EXPECT_EQ(metaroom::bridge_samples(two, 0.07, 0.008, 8).size(), 7u);  // 8 ... 56 mm
  EXPECT_TRUE(metaroom::bridge_samples(two, 0.07, 0.0, 8).empty());
}

}  // namespace

namespace {

using metaroom::project_onto_local_planes_incremental;

/// The full in-place projection of `c` (what project_onto_local_planes_incremental must equal).
PointCloud projected_in_full(PointCloud c) {
  EXPECT_TRUE(project_onto_local_planes(c, c, all(c), measured()).ok);
  return c;
}

/// Two walls meeting in a corner (x = 4 and y = 1) plus a few loose points: planes, an edge
/// and sparse spots.
PointCloud corner(unsigned seed) {
  PointCloud c = noisy_wall(0.005, seed);
  std::mt19937 rng(seed + 100);
  std::normal_distribution<float> noise(0.f, 0.005f);
  for (int ix = 0; ix < 60; ++ix)
    for (int iz = 0; iz < 100; ++iz)
      c.xyz.emplace_back(3.4f + 0.01f * ix, 1.f + noise(rng), 1.f + 0.01f * iz);
  for (int k = 0; k < 20; ++k) c.xyz.emplace_back(3.f + 0.05f * k, 0.3f, 2.5f);
  return c;
}

void expect_bitwise_equal(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    differ += std::memcmp(a.xyz[i].data(), b.xyz[i].data(), sizeof(float) * 3) != 0;
  EXPECT_EQ(differ, 0u);
}

}  // namespace

// The incremental path rests on this: a point's projection is a function of its position and
// the positions within the radius, summed in an order fixed by position, so any order of the
// reference (the daemon's core comes back from the store in key order) or any subset of it that
// holds the point's block gives the same floats.
TEST(Surface, TheProjectionIsTheSameBitForBitForAnyOrderOrBlockHoldingSubsetOfTheReference) {
  const PointCloud raw = corner(5);
  const PointCloud expected = projected_in_full(raw);
  PointCloud shuffled = raw;
  std::vector<std::size_t> perm = all(raw);
  std::mt19937 rng(9);
  std::shuffle(perm.begin(), perm.end(), rng);
  for (std::size_t i = 0; i < raw.size(); ++i) shuffled.xyz[i] = raw.xyz[perm[i]];
  const PointCloud got = projected_in_full(shuffled);
  for (std::size_t i = 0; i < raw.size(); ++i) ASSERT_EQ(got.xyz[i], expected.xyz[perm[i]]) << i;
  // A subset: the points within 12 cm (more than a 3-cell block of 4 cm) of one query.
  const std::size_t q = 5050;
  PointCloud near;
  for (const auto& p : raw.xyz)
    if ((p - raw.xyz[q]).cwiseAbs().maxCoeff() < 0.12f) near.xyz.push_back(p);
  PointCloud one = raw;
  ASSERT_TRUE(project_onto_local_planes(near, one, {q}, measured()).ok);
  EXPECT_EQ(one.xyz[q], expected.xyz[q]);
}

// The hole rules project a few thousand samples onto the meta-room's planes and read only the
// reference points near them (indices_near at the radius): the same floats as the whole reference.
TEST(Surface, SamplesProjectedOntoTheReferencePointsNearThemAloneGetTheSameFloats) {
  const PointCloud reference = corner(6);
  PointCloud samples;
  std::mt19937 rng(21);
  std::uniform_int_distribution<std::size_t> pick(0, reference.size() - 1);
  std::normal_distribution<float> jitter(0.f, 0.004f);
  for (int k = 0; k < 300; ++k)
    samples.xyz.push_back(reference.xyz[pick(rng)] +
                          Eigen::Vector3f(jitter(rng), jitter(rng), jitter(rng)));
  const auto params = measured();
  PointCloud whole = samples, near = samples;
  std::vector<char> moved_whole, moved_near;
  ASSERT_TRUE(project_onto_local_planes(reference, whole, all(samples), params, &moved_whole).ok);
  const PointCloud cropped =
      metaroom::select(reference, metaroom::indices_near(reference, samples, params.radius));
  ASSERT_LT(cropped.size(), reference.size());
  ASSERT_TRUE(project_onto_local_planes(cropped, near, all(samples), params, &moved_near).ok);
  EXPECT_EQ(moved_near, moved_whole);
  EXPECT_GT(std::count(moved_whole.begin(), moved_whole.end(), 1), 100);
  expect_bitwise_equal(near, whole);
}

// Adds, removes, both, at random, and the cloud reordered (as a store reload reorders the core):
// the incremental projection equals the full one bit for bit, and fits only a part again.
TEST(Surface, AnIncrementalProjectionEqualsTheFullOneBitForBitAfterRandomAddsAndRemoves) {
  const PointCloud before = corner(3);
  const PointCloud before_projected = projected_in_full(before);
  for (int variant = 0; variant < 3; ++variant) {  // 0 adds, 1 removes, 2 both
    std::mt19937 rng(40 + variant);
    std::uniform_real_distribution<float> u(0.f, 1.f);
    PointCloud after;
    for (const auto& p : before.xyz)
      if (variant == 0 || u(rng) > 0.01f) after.xyz.push_back(p);  // 1 % removed
    if (variant != 1) {
      std::normal_distribution<float> noise(0.f, 0.005f);
      for (int k = 0; k < 150; ++k)  // 1 % added on the wall, some at the corner
        after.xyz.emplace_back(4.f + noise(rng), u(rng), 1.f + u(rng));
    }
    std::shuffle(after.xyz.begin(), after.xyz.end(), rng);
    const PointCloud expected = projected_in_full(after);
    PointCloud got = after;
    const auto r =
        project_onto_local_planes_incremental(before.xyz, before_projected.xyz, got, measured());
    ASSERT_TRUE(r.ok) << r.failure;
    EXPECT_TRUE(r.incremental) << r.note;
    EXPECT_GT(r.changed, 50u);
    EXPECT_GT(r.reused, after.size() / 10) << variant;
    EXPECT_LT(r.reprojected, after.size()) << variant;
    EXPECT_EQ(r.reused + r.reprojected, after.size());
    expect_bitwise_equal(got, expected);
  }
}

// Points added at the radius, just inside and just outside it (float against double
// distances): every point whose fit includes one is fitted again.
TEST(Surface, AnIncrementalProjectionEqualsTheFullOneWithPointsAddedAtTheRadius) {
  const PointCloud before = noisy_wall(0.005, 21);
  const PointCloud before_projected = projected_in_full(before);
  PointCloud after = before;
  std::mt19937 rng(5);
  std::uniform_int_distribution<std::size_t> pick(0, before.size() - 1);
  std::uniform_real_distribution<double> angle(0.0, 2.0 * M_PI);
  for (int k = 0; k < 60; ++k) {
    const Eigen::Vector3d p = before.xyz[pick(rng)].cast<double>();
    const double a = angle(rng);
    const double d = 0.04 * (1.0 + (k % 3 - 1) * 1e-7);  // inside, at, outside
    after.xyz.push_back((p + d * Eigen::Vector3d(0.0, std::cos(a), std::sin(a))).cast<float>());
  }
  const PointCloud expected = projected_in_full(after);
  PointCloud got = after;
  const auto r =
      project_onto_local_planes_incremental(before.xyz, before_projected.xyz, got, measured());
  ASSERT_TRUE(r.incremental) << r.note;
  EXPECT_EQ(r.changed, 60u);
  expect_bitwise_equal(got, expected);
}

TEST(Surface, AnIncrementalProjectionWithoutAPreviousOneOrWithMostPointsChangedFitsThemAll) {
  const PointCloud raw = noisy_wall(0.005, 2);
  const PointCloud expected = projected_in_full(raw);
  PointCloud got = raw;
  auto r = project_onto_local_planes_incremental({}, {}, got, measured());
  EXPECT_FALSE(r.incremental);
  EXPECT_EQ(r.note, "no previous projection");
  expect_bitwise_equal(got, expected);
  // A previous cloud with nothing in common: all changed, the full path.
  PointCloud other = noisy_wall(0.005, 3);
  const PointCloud other_projected = projected_in_full(other);
  got = raw;
  r = project_onto_local_planes_incremental(other.xyz, other_projected.xyz, got, measured());
  EXPECT_FALSE(r.incremental);
  EXPECT_NE(r.note.find("changed"), std::string::npos) << r.note;
  expect_bitwise_equal(got, expected);
  // Nothing changed: every point reused.
  got = raw;
  r = project_onto_local_planes_incremental(raw.xyz, expected.xyz, got, measured());
  EXPECT_TRUE(r.incremental);
  EXPECT_EQ(r.reused, raw.size());
  EXPECT_EQ(r.reprojected, 0u);
  expect_bitwise_equal(got, expected);
}
