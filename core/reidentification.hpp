#pragma once
// Re-identification (meta-rooms paper, end of VI): an observation's dynamic clusters are matched
// to known tracks with the paper's cues (proximity within a 1 m radius, similar point count,
// height above the ground, width) plus a colour histogram and optionally VFH, solved as ONE
// minimum-cost assignment per observation (Hungarian, core/assignment.hpp) with a "new track"
// option per cluster. A cluster is compared with the track's model (up to model_views kept
// views: the meta-object), taking the best-fitting view, so a chair seen from its back today is
// compared with the view of its back from last week, not only with yesterday's front.
// Tracks of other rooms are candidates too (objects travel) when they were missing at their own
// room's last observation, with other_room_cost replacing proximity. An unmatched track whose last
// points are still there in the observation (presence_fraction of those the sweep observed; hidden
// ones, behind something nearer, are no evidence) counts as seen "as structure" (it stands still
// and was absorbed into the meta-room); a track unseen for close_after_misses observations of its
// room, or close_after_seconds, is closed.
//
// Threading: pure functions; reidentify() mutates only the TrackSet it is given.

#include "core/cloud.hpp"
#include "core/params.hpp"
#include "core/track.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace metaroom {

/// One dynamic cluster of an observation (map frame), e.g. from engineer A's dynamic clusters.
struct ObjectView {
  PointCloud cloud;  ///< the cluster's points, map frame, rgb when available
  std::string kind;  ///< detector class of the cluster ("" when none)
};

/// The cues of a view. `floor_z` is the room's floor height [m]; VFH is computed when
/// `with_vfh` (needs >= 10 points; otherwise left empty).
ViewDescriptor describe_view(const PointCloud& cloud, double floor_z, bool with_vfh);

/// The colour histogram of a cloud's rgb (all zero when it has none).
ColourHistogram colour_histogram(const PointCloud& cloud);

/// Bhattacharyya distance sqrt(1 - sum sqrt(p q)) of two normalised histograms [0,1].
double histogram_distance(const float* p, const float* q, std::size_t n);

/// Each cue's cost of matching a view to one model view (each 1 at one tolerance off).
struct CueCosts {
  double proximity = 0.0;
  double height = 0.0;
  double width = 0.0;
  double count = 0.0;
  double colour = 0.0;
  double vfh = 0.0;
  double kind = 0.0;   ///< 1 when the view's detector class and the track's kind differ
  double total = 0.0;  ///< weighted sum
};

/// Costs of matching `view` to `track` (best model view); `same_room` decides proximity vs
/// other_room_cost. total is +infinity when the track is out of reach (max_distance).
CueCosts match_cost(const ViewDescriptor& view, const Track& track, bool same_room,
                    const ReidParams& params);

/// The same with the track's motion state: `there_fraction` is the share of the track's last
/// points that the current observation still has in place (-1: unknown). A track that left its
/// place (share <= left_place_fraction) pays little for moves up to move_radius.
CueCosts match_cost(const ViewDescriptor& view, const Track& track, bool same_room,
                    const ReidParams& params, double there_fraction);

/// The proximity part of a same-room match cost at xy distance `d` [m] (see match_cost).
double proximity_cost(double d, double there_fraction, const ReidParams& params);

struct ReidInput {
  std::string room;
  std::int64_t stamp_ns = 0;  ///< [ns since the Unix epoch, UTC]
  double floor_z = 0.0;       ///< [m]
  std::vector<ObjectView> views;
  /// The whole observation (map frame), for the presence test of unmatched tracks; may be null.
  const PointCloud* observation = nullptr;
};

struct ViewMatch {
  std::int64_t track_id = 0;  ///< the track this view now belongs to
  bool new_track = false;
  bool other_room = false;  ///< matched a track last seen in another room
  CueCosts costs;           ///< of the chosen match (zero for new tracks)
};

struct ReidResult {
  bool ok = false;
  std::string failure;             ///< why not ok (bad input: empty room name, inconsistent cloud)
  std::vector<ViewMatch> matches;  ///< one per input view, in order
  std::vector<std::int64_t> new_tracks;            ///< ids created
  std::vector<std::int64_t> present_as_structure;  ///< unmatched tracks found still in place
  std::vector<std::int64_t> closed;                ///< tracks closed by this observation
  std::size_t candidates = 0;                      ///< open tracks considered [count]
  std::size_t empty_views = 0;                     ///< views without finite points, skipped [count]
  double total_cost = 0.0;                         ///< of the assignment
  double seconds = 0.0;                            ///< [s]
};

/// Matches the observation's views to `tracks` and updates them (trajectories, models, visits,
/// misses, closing). Views with no finite point get track_id 0 and are counted in empty_views.
ReidResult reidentify(TrackSet& tracks, const ReidInput& input, const ReidParams& params);

}  // namespace metaroom
