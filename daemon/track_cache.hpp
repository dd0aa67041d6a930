#pragma once
// The site's tracks as re-identification needs them (core TrackSet: models, last points, visits),
// kept in memory by the daemon and rebuilt from the store when it starts, so re-identification
// costs milliseconds per observation instead of re-reading every track's objects each time.
//
// The store is the truth: the set is rebuilt from tracks, trajectories and the objects' clouds
// (load_tracks below), and every change reaches it only after the commit that wrote it
// (TrackCache::install). Core track ids are the store's track ids; tracks created by an
// observation get a provisional id until their commit returns the store's.
//
// Threading: TrackCache may be shared by all workers. Hold lock() from reading tracks() until
// install() (or until giving up): observations of two rooms must not update the tracks from the
// same copy, since objects travel between rooms. The lock is held only around
// re-identification and the commit, not around the meta-room update.

#include "core/params.hpp"
#include "core/track.hpp"
#include "storage/object_box.hpp"
#include "storage/store.hpp"

#include <mutex>

namespace metaroom::daemon {

/// Rebuilds the open tracks from the store: trajectory (every stored sighting), model (the last
/// model_views sightings' clouds described again), last points (of the last sighting), visits and
/// misses (the room's processed observations since the track's first / last sighting).
TrackSet load_tracks(storage::Store& store, const CoreParams& params);

class TrackCache {
 public:
  std::unique_lock<std::mutex> lock() { return std::unique_lock<std::mutex>(mutex_); }

  /// The tracks, loaded from `store` on the first call. Call with lock() held.
  const TrackSet& tracks(storage::Store& store, const CoreParams& params);

  /// Replaces the set after a successful commit. Call with lock() held.
  void install(TrackSet tracks) { tracks_ = std::move(tracks); }

  /// Starts from no tracks (rebuild: a new generation re-identifies from scratch).
  void start_empty() {
    tracks_ = TrackSet{};
    loaded_ = true;
  }

 private:
  std::mutex mutex_;
  bool loaded_ = false;
  TrackSet tracks_;
};

}  // namespace metaroom::daemon
