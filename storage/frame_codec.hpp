#pragma once
// Blobs for raw organized frames (a sweep "as received"): the width x height grid is kept, and
// so are the "no return" pixels (NaN in every coordinate). Positions are quantized to
// `quantum` (0.1 mm default: finer than any RGB-D sensor resolves, so the frame can be rebuilt
// as the robot sent it), delta-coded along the raster, byte-transposed and zstd-compressed, with
// a validity bitmap for the no-return pixels; rgb (and labels) are kept for every pixel.
// Header: magic "MRF1", version, flags, width, height, quantum, sizes, CRC-32.
// A pixel with any non-finite coordinate decodes as NaN in all three.

#include "core/cloud.hpp"
#include "storage/cloud_codec.hpp"  // CodecError

#include <cstdint>
#include <vector>

namespace metaroom::storage {

struct FrameCodecParams {
  double quantum = 0.0001;  ///< position quantum [m]
  int zstd_level = 3;       ///< raw frames are large: a fast level
};

/// Encodes an organized cloud of width x height points (row-major). Throws CodecError when the
/// size does not match, channels are inconsistent, or a finite coordinate is out of range.
std::vector<std::uint8_t> encode_frame(const PointCloud& organized, int width, int height,
                                       const FrameCodecParams& params = {});

struct DecodedFrame {
  PointCloud cloud;  ///< organized, width * height points, NaN where there was no return
  int width = 0;
  int height = 0;
};

/// Decodes a frame blob. Throws CodecError for anything malformed.
DecodedFrame decode_frame(const std::uint8_t* data, std::size_t size);
inline DecodedFrame decode_frame(const std::vector<std::uint8_t>& blob) {
  return decode_frame(blob.data(), blob.size());
}

}  // namespace metaroom::storage
