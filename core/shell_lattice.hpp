#pragma once
// The published room shell on a lattice of the room's own planes (PublishParams::shell_lattice).
//
// Every order of the observations samples the floor, the ceiling and the bounding walls
// differently: an order keeps its first view's samples, at the far walls 1-2 cm apart, and two
// orders' samples of the same wall then lie 1-2 cm apart too, so up to a few tenths of a percent
// of a meta-room differs from another at the paper's 1 cm (Table I) on surfaces both hold.
// On a lattice whose axes and origin are the room's own geometry (a corner of the room polygon,
// a wall's direction, the floor), which every order estimates alike to a few millimetres, both
// publish the same samples wherever both saw the surface.
//
// Threading: pure function; safe to call concurrently.

#include "core/cloud.hpp"
#include "core/room_bounds.hpp"

#include <cstddef>

namespace metaroom {

struct ShellLatticeParams {
  double spacing = 0.0;    ///< lattice side on each plane (0: off) [m]
  double distance = 0.02;  ///< points this near the floor, ceiling or a bounding wall [m]
  /// Gaps between sampled cells narrower than this are filled (a morphological closing with a
  /// disc of radius gap / 2): a sparse sampling becomes a whole sheet, its edges stay [m]
  double gap = 0.04;
};

struct ShellLatticeResult {
  std::size_t planes = 0;        ///< planes with a lattice [count]
  std::size_t shell_points = 0;  ///< input points replaced by the lattice [count]
  std::size_t samples = 0;       ///< lattice samples published [count]
  std::size_t filled = 0;  ///< of those, cells of a closed gap (no point of their own) [count]
};

/// `cloud` with its points within `distance` of the floor, the ceiling or a bounding wall of
/// `bounds` (the nearest of them) replaced by the cells of a `spacing` lattice on that plane:
///  - a wall's lattice starts at its edge of the room polygon (counter-clockwise) on the floor,
///    u along the wall, v up the wall; the floor's and the ceiling's at the start of the polygon
///    edge nearest the +x direction, u along that edge;
///  - a cell with points is published at its centre, offset from the plane by their mean
///    distance (the published sheet's, which the local planes already denoised);
///  - an empty cell of the closing of the sampled cells (dilated, then eroded, by a disc of
///    radius gap / 2) is published too, offset by the mean of its sampled neighbours' in the
///    disc: the gaps of a sparse sampling fill, the surface's edges do not grow;
///  - each sample keeps the channels of its cell's point nearest the centre (a filled cell's:
///    of its first sampled neighbour).
/// Points on no plane come first, in their order, then the samples in the lattices' order.
/// `cloud` is returned as it is when spacing is not > 0 or `bounds` has no walls; a wall with
/// no polygon edge along it keeps its points.
PointCloud shell_on_lattice(const PointCloud& cloud, const RoomBounds& bounds,
                            const ShellLatticeParams& params, ShellLatticeResult* result = nullptr);

}  // namespace metaroom
