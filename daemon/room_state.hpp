#pragma once
// A room's meta-room state (core MetaRoom) as the store keeps it, so that every observation is
// processed from the store alone (a restart, a second worker or `rebuild` see the same state):
//   cloud    = the raw core: the room's metaroom_cores row when it holds a cloud (the version is
//              then the published, denoised meta-room: PublishParams), else the latest version
//              (an older database, or publishing off when it was written: noted when on now);
//              a core row of another version than the latest is a damaged store (StoreError);
//   bounds   = the room record's `bounds` (JSON below), found once at initialisation (paper IV-A);
//   history  = the room's last sliding-window observations of this generation that were
//              registered (stored registered and cropped, map frame), oldest first (paper IV-C).
//   movers   = the room record's `bounds` JSON, key "movers" (format "movers_format": 1): what
//              the occlusion rule removed (docs/metaroom.md "Movers"). Records written before it
//              existed have no such key: no movers. Rewritten whenever an update remembers one.
//   shell_layer = the room's metaroom_layers row (OcclusionParams::shell_layer_voxel > 0 only),
//              used when it belongs to the latest version and has the configured voxel; when
//              the core is not stored apart the version holds core + published layer, so the
//              layer's points are taken back out of it to give the core (at the store's quantum).
//
// Threading: free functions; the Store they are given is used by the calling thread only.

#include "core/metaroom.hpp"
#include "storage/store.hpp"

#include <optional>
#include <string>
#include <vector>

namespace metaroom::daemon {

/// RoomBounds as JSON (floor_z, ceiling_z, walls [[nx,ny,nz,d]...], polygon [[x,y]...],
/// from_walls, centre [x,y], fallback_range), with the meta-room's movers (movers_format 1,
/// movers [{centroid [x,y,z], z_max, extent, points, version, seen_standing, moved}...]).
std::string room_bounds_to_json(const RoomBounds& bounds, const std::vector<Mover>& movers = {});

/// The movers of room_bounds_to_json()'s form; none when the key is absent (older records);
/// nullopt (with `error` set) when they are malformed or of another format.
std::optional<std::vector<Mover>> movers_from_json(const std::string& text, std::string* error);

/// Parses room_bounds_to_json()'s form; nullopt (with `error` set) for anything else.
std::optional<RoomBounds> room_bounds_from_json(const std::string& text, std::string* error);

struct LoadedRoom {
  MetaRoom room;           ///< initialised == false when the room has no version yet
  bool bounds_recomputed;  ///< the stored bounds were missing or unreadable: found again from
                           ///< the latest version (and should be written back)
  std::string note;        ///< why they were recomputed, and anything else not restored as
                           ///< stored ("; "-separated; empty: all restored)
};

/// The shell layer as the store keeps it (with no version: the store sets it).
storage::ShellLayerRecord shell_layer_record(const ShellLayer& layer, double voxel);

/// The state above for `room_id`. `window` is SlidingWindowParams::window.
LoadedRoom load_room_state(storage::Store& store, storage::Id room_id, int generation,
                           const CoreParams& params);

}  // namespace metaroom::daemon
