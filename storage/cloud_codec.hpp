#pragma once
// The cloud codec: compact blobs for unorganized clouds (observations, meta-room snapshots and
// deltas, object points).
//
// Layout (little-endian): a 64-byte header (magic "MRC1", format version, flags for the optional
// channels, point count, quantum, quantized origin, sensor origin, payload sizes, CRC-32 of header
// and payload), then one zstd frame holding
//   positions: quantized to `quantum` (1 mm default), offset by the per-axis minimum, sorted by
//              Morton code (a locality-preserving order) and written as LEB128 varints of the
//              Morton-code deltas;
//   rgb:       three byte planes G, R-G, B-G (a decorrelating colour transform), each
//              delta-coded along the Morton order;
//   labels:    four byte planes of the 32-bit labels (optional).
//
// Order: decode returns the points in Morton order, NOT the order they were given in. Meta-room
// versions are sets at the quantum, so nothing in the store depends on the input order.
// Exactness: decode(encode(c)) holds every point of c rounded to the quantum (bit-exact: encoding
// the decoded cloud again yields the same positions). Duplicate points are kept.
// Corrupt or truncated blobs are detected (CRC-32, sizes, zstd) and reported as CodecError.

#include "core/cloud.hpp"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace metaroom::storage {

class CodecError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CloudCodecParams {
  double quantum = 0.001;  ///< position quantum [m]; positions are rounded to it
  int zstd_level = 9;      ///< zstd level (encode speed only; decode speed does not depend on it)
  bool keep_rgb = true;    ///< store the rgb channel when the cloud has one
  bool keep_label = true;  ///< store the label channel when the cloud has one
};

/// What the header says, without decompressing.
struct CloudBlobInfo {
  std::uint16_t version = 0;
  std::uint32_t count = 0;
  bool has_rgb = false;
  bool has_label = false;
  double quantum = 0.0;  ///< [m]
  Eigen::Vector3f sensor_origin = Eigen::Vector3f::Zero();
};

/// Encodes a cloud. Throws CodecError for non-finite points, inconsistent channels, a
/// non-positive quantum, or an extent over 2^21 quanta per axis (2.1 km at 1 mm).
std::vector<std::uint8_t> encode_cloud(const PointCloud& cloud,
                                       const CloudCodecParams& params = {});

/// Decodes a blob (points in Morton order). Throws CodecError for anything malformed.
PointCloud decode_cloud(const std::uint8_t* data, std::size_t size);
inline PointCloud decode_cloud(const std::vector<std::uint8_t>& blob) {
  return decode_cloud(blob.data(), blob.size());
}

/// Reads and checks the header only (no CRC over the payload). Throws CodecError.
CloudBlobInfo peek_cloud(const std::uint8_t* data, std::size_t size);

}  // namespace metaroom::storage
