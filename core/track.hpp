#pragma once
// A tracked object ("meta-object" of the meta-rooms paper, end of VI): its state, its model
// built from the views matched to it, and its trajectory (time, room, centroid, box). Plain data,
// so the store can keep it as it is.

#include "core/cloud.hpp"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace metaroom {

/// A gravity-aligned oriented box in the map frame (z up): objects stand on floors, so the box
/// turns about z only; x-y axes from the principal axes of the points' x-y spread.
struct ObjectBox {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< [m]
  double yaw = 0.0;                                  ///< angle of the first side's axis [rad]
  Eigen::Vector3d sides = Eigen::Vector3d::Zero();   ///< side lengths along (yaw, yaw+90deg, z) [m]
};

/// The box of a cloud's finite points (all zero for an empty cloud).
ObjectBox fit_object_box(const PointCloud& cloud);

/// True when (x, y) is inside the box's footprint grown by `margin` [m].
bool box_footprint_contains(const ObjectBox& box, double x, double y, double margin);

/// Hue-saturation histogram with grey bins: 12 hues x 2 saturations + 4 grey levels, sums to 1.
constexpr int kColourBins = 28;
using ColourHistogram = std::array<float, kColourBins>;

/// What re-identification compares: one view's cues (meta-rooms paper: size, height above the
/// ground, width; plus colour and, when enabled, VFH).
struct ViewDescriptor {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< [m], map frame
  ObjectBox box;
  std::size_t points = 0;    ///< [count]
  double top = 0.0;          ///< highest point above the floor [m]
  double width = 0.0;        ///< longer horizontal side [m]
  bool has_colour = false;   ///< false when the cloud had no rgb
  ColourHistogram colour{};  ///< normalised
  std::vector<float> vfh;    ///< VFH signature normalised to sum 1; empty when not computed
  std::string kind;          ///< detector class of the view ("" when none)
};

/// One place and time the track was seen.
struct TrajectoryPoint {
  std::int64_t stamp_ns = 0;  ///< [ns since the Unix epoch, UTC]
  std::string room;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< [m], map frame
  ObjectBox box;
  std::size_t points = 0;     ///< [count]
  bool as_structure = false;  ///< seen in place but as part of the observed structure, not as a
                              ///< dynamic cluster (it was absorbed into the meta-room)
};

struct Track {
  std::int64_t id = 0;
  bool open = true;                       ///< closed tracks are never matched again
  std::string room;                       ///< room of the last sighting
  std::string kind;                       ///< most voted detector class ("" when none)
  std::map<std::string, int> kind_votes;  ///< detector class -> views [count]
  int visits = 0;  ///< observations of its room since it was first seen, the first included
  int misses = 0;  ///< consecutive observations of its room without it [count]
  std::int64_t first_ns = 0;                 ///< [ns]
  std::int64_t last_ns = 0;                  ///< last sighting [ns]
  std::vector<TrajectoryPoint> trajectory;   ///< sightings in time order
  std::vector<ViewDescriptor> views;         ///< the model: matched views kept (most diverse)
  std::vector<Eigen::Vector3f> last_points;  ///< subsample of the last view (presence test) [m]

  /// Sightings: trajectory points (matched views and structure sightings).
  int sightings() const { return static_cast<int>(trajectory.size()); }
};

/// All tracks of a site and the next id to give; what re-identification reads and updates.
struct TrackSet {
  std::vector<Track> tracks;
  std::int64_t next_id = 1;
  /// The track with `id`, or nullptr.
  const Track* find(std::int64_t id) const;
};

}  // namespace metaroom
