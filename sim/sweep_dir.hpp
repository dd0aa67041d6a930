#pragma once
// The sweep directory format (docs/formats.md): the one way sweeps travel as files.
//   DIR/sweep.json      room, robot, sweep_id, start_ns, frames (file, stamp_ns, T_map_camera,
//                       intrinsics, optional detections and odometry)
//   DIR/frame_NNN.pcd   organized cloud in the camera optical frame, x y z rgb label, NaN = no
//   return DIR/gt.json         simulator ground truth (optional)
// A dataset is ROOT/<room>/<NNN>_<sweep_id>/ plus ROOT/scenario.json.
//
// Everything read here comes from outside: every size, key and number is validated and a bad file
// is reported as a SweepDirError that names the file and what is wrong. Functions are reentrant
// (no shared state); call them from any thread.

#include "core/sweep.hpp"
#include "sim/ground_truth.hpp"

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace metaroom {

/// A sweep directory (or PCD, or gt.json) that cannot be read; what() names the file.
class SweepDirError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads DIR/sweep.json and every frame it lists. Frames must be organized with exactly the
/// intrinsics' width x height points. PCDs may be ascii, binary or binary_compressed with fields
/// x y z and optionally rgb or rgba and label; missing channels stay empty in the PointCloud.
Sweep read_sweep_dir(const std::filesystem::path& dir);

/// Reads DIR/gt.json. Throws SweepDirError when it is missing or malformed.
GroundTruth read_ground_truth(const std::filesystem::path& dir);

/// True when DIR/gt.json exists.
bool has_ground_truth(const std::filesystem::path& dir);

/// Writes DIR/sweep.json and DIR/frame_NNN.pcd (creating DIR), and DIR/gt.json when `gt` is
/// given. Output is byte-identical for identical input. Frame files are named frame_000.pcd ...
/// in the order of sweep.frames. Throws SweepDirError on invalid input or IO failure.
void write_sweep_dir(const std::filesystem::path& dir, const Sweep& sweep,
                     const GroundTruth* gt = nullptr);

/// Writes only DIR/gt.json.
void write_ground_truth(const std::filesystem::path& dir, const GroundTruth& gt);

/// The sweep directories of a dataset: ROOT/<room>/<NNN>_<sweep_id>/ holding a sweep.json,
/// sorted by room then by name (so by observation index). Throws when ROOT is not a directory.
std::vector<std::filesystem::path> list_sweep_dirs(const std::filesystem::path& root);

/// An organized cloud as stored in a PCD file.
struct PcdCloud {
  PointCloud cloud;
  int width = 0;
  int height = 0;
};

/// Reads a PCD (any encoding PCL reads) with fields x y z [rgb|rgba] [label].
PcdCloud read_pcd(const std::filesystem::path& file);

/// Writes a binary PCD with fields x y z rgb label (rgb as PCL's packed float, label uint32;
/// missing channels are written as 0). `cloud.size()` must be width * height.
void write_pcd(const std::filesystem::path& file, const PointCloud& cloud, int width, int height);

/// The 16 row-major numbers of a rigid transform, and back (validated: finite, last row 0 0 0 1,
/// rotation orthonormal within 1e-4). `what` names the value in the error message.
std::vector<double> to_row_major(const Eigen::Isometry3d& T);
Eigen::Isometry3d from_row_major(const std::vector<double>& m, const std::string& what);

}  // namespace metaroom
