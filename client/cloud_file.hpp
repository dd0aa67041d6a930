#pragma once
// Writes clouds for other tools: binary PCD (x y z rgb, PCL's packed float rgb) or binary
// little-endian PLY (x y z + uchar red green blue), chosen by the file extension. Written by
// hand so that metaroomctl does not link PCL's io; both formats load in PCL, CloudCompare and
// MeshLab.

#include "core/cloud.hpp"

#include <string>

namespace metaroom::client {

/// Throws std::runtime_error naming the file for an unknown extension or a write failure.
void write_cloud_file(const std::string& path, const PointCloud& cloud);

/// True when `path` ends in .pcd or .ply (case-insensitive).
bool is_cloud_file_name(const std::string& path);

}  // namespace metaroom::client
