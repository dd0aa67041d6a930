#include "storage/frame_codec.hpp"

#include "storage/byte_io.hpp"

#include <zlib.h>
#include <zstd.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

namespace metaroom::storage {

namespace {

using detail::get;
using detail::put;
using detail::unzigzag;
using detail::zigzag;

constexpr char kMagic[4] = {'M', 'R', 'F', '1'};
constexpr std::uint16_t kVersion = 1;
constexpr std::size_t kHeaderSize = 40;
constexpr std::uint16_t kFlagRgb = 1;
constexpr std::uint16_t kFlagLabel = 2;
constexpr int kMaxSide = 1 << 15;

std::uint32_t crc_of(const std::uint8_t* header, const std::uint8_t* payload, std::size_t n) {
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32_z(crc, header, kHeaderSize - 4);
  crc = crc32_z(crc, payload, n);
  return static_cast<std::uint32_t>(crc);
}

// Appends 32-bit values as four byte planes (low byte plane first): small deltas leave the high
// planes almost all zero, which zstd compresses to nearly nothing.
void put_planes(std::vector<std::uint8_t>& out, const std::vector<std::uint32_t>& v) {
  const std::size_t at = out.size();
  out.resize(at + 4 * v.size());
  for (int b = 0; b < 4; ++b) {
    std::uint8_t* plane = out.data() + at + b * v.size();
    for (std::size_t i = 0; i < v.size(); ++i)
      plane[i] = static_cast<std::uint8_t>(v[i] >> (8 * b));
  }
}
void get_planes(const std::uint8_t* in, std::size_t n, std::vector<std::uint32_t>& v) {
  v.assign(n, 0);
  for (int b = 0; b < 4; ++b) {
    const std::uint8_t* plane = in + b * n;
    for (std::size_t i = 0; i < n; ++i) v[i] |= std::uint32_t{plane[i]} << (8 * b);
  }
}

}  // namespace

std::vector<std::uint8_t> encode_frame(const PointCloud& organized, int width, int height,
                                       const FrameCodecParams& params) {
  if (width <= 0 || height <= 0 || width > kMaxSide || height > kMaxSide) {
    throw CodecError("encode_frame: bad size " + std::to_string(width) + "x" +
                     std::to_string(height));
  }
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  if (organized.size() != n) {
    throw CodecError("encode_frame: " + std::to_string(organized.size()) + " points for a " +
                     std::to_string(width) + "x" + std::to_string(height) + " frame");
  }
  if (!organized.consistent()) throw CodecError("encode_frame: inconsistent channels");
  if (!(std::isfinite(params.quantum) && params.quantum > 0)) {
    throw CodecError("encode_frame: quantum must be positive");
  }
  const double inv = 1.0 / params.quantum;
  std::vector<std::uint8_t> mask((n + 7) / 8, 0);
  std::vector<std::uint32_t> axis[3];
  std::int64_t prev[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = organized.xyz[i];
    if (!(std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z()))) continue;
    mask[i / 8] = static_cast<std::uint8_t>(mask[i / 8] | (1u << (i % 8)));
    for (int a = 0; a < 3; ++a) {
      const double r = std::nearbyint(static_cast<double>(p[a]) * inv);
      if (std::fabs(r) > 1.0e9) throw CodecError("encode_frame: coordinate out of range");
      const auto qi = static_cast<std::int64_t>(r);
      axis[a].push_back(zigzag(static_cast<std::int32_t>(qi - prev[a])));
      prev[a] = qi;
    }
  }
  const bool rgb = organized.has_rgb();
  const bool label = organized.has_label();
  std::vector<std::uint8_t> raw(mask);
  for (int a = 0; a < 3; ++a) put_planes(raw, axis[a]);
  if (rgb) {
    for (int shift = 16; shift >= 0; shift -= 8) {
      std::uint8_t last = 0;
      for (std::size_t i = 0; i < n; ++i) {
        const auto c = static_cast<std::uint8_t>(organized.rgb[i] >> shift);
        raw.push_back(static_cast<std::uint8_t>(c - last));
        last = c;
      }
    }
  }
  if (label) put_planes(raw, organized.label);

  std::vector<std::uint8_t> out(kHeaderSize + ZSTD_compressBound(raw.size()));
  const std::size_t z = ZSTD_compress(out.data() + kHeaderSize, out.size() - kHeaderSize,
                                      raw.data(), raw.size(), params.zstd_level);
  if (ZSTD_isError(z)) throw CodecError(std::string("encode_frame: zstd: ") + ZSTD_getErrorName(z));
  out.resize(kHeaderSize + z);
  std::vector<std::uint8_t> h;
  h.insert(h.end(), kMagic, kMagic + 4);
  put<std::uint16_t>(h, kVersion);
  put<std::uint16_t>(h,
                     static_cast<std::uint16_t>((rgb ? kFlagRgb : 0) | (label ? kFlagLabel : 0)));
  put<std::int32_t>(h, width);
  put<std::int32_t>(h, height);
  put<double>(h, params.quantum);
  put<std::uint32_t>(h, static_cast<std::uint32_t>(axis[0].size()));
  put<std::uint32_t>(h, static_cast<std::uint32_t>(raw.size()));
  put<std::uint32_t>(h, static_cast<std::uint32_t>(z));
  put<std::uint32_t>(h, 0);
  std::memcpy(out.data(), h.data(), kHeaderSize);
  const std::uint32_t crc = crc_of(out.data(), out.data() + kHeaderSize, z);
  std::memcpy(out.data() + kHeaderSize - 4, &crc, 4);
  return out;
}

DecodedFrame decode_frame(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr || size < kHeaderSize) throw CodecError("frame blob truncated (no header)");
  if (std::memcmp(data, kMagic, 4) != 0) throw CodecError("frame blob: bad magic (not MRF1)");
  const auto version = get<std::uint16_t>(data + 4);
  const auto flags = get<std::uint16_t>(data + 6);
  const auto width = get<std::int32_t>(data + 8);
  const auto height = get<std::int32_t>(data + 12);
  const auto quantum = get<double>(data + 16);
  const auto valid = get<std::uint32_t>(data + 24);
  const auto raw_size = get<std::uint32_t>(data + 28);
  const auto payload_size = get<std::uint32_t>(data + 32);
  const auto crc = get<std::uint32_t>(data + 36);
  if (version != kVersion)
    throw CodecError("frame blob: unsupported version " + std::to_string(version));
  if ((flags & ~(kFlagRgb | kFlagLabel)) != 0) throw CodecError("frame blob: unknown flags");
  if (width <= 0 || height <= 0 || width > kMaxSide || height > kMaxSide) {
    throw CodecError("frame blob: bad size in header");
  }
  if (!(std::isfinite(quantum) && quantum > 0)) throw CodecError("frame blob: bad quantum");
  if (size - kHeaderSize != payload_size) throw CodecError("frame blob: truncated or padded");
  const std::size_t n = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  const std::uint64_t expect = (n + 7) / 8 + std::uint64_t{valid} * 12 +
                               ((flags & kFlagRgb) ? 3 * n : 0) +
                               ((flags & kFlagLabel) ? 4 * n : 0);
  if (valid > n || expect != raw_size) throw CodecError("frame blob: inconsistent sizes in header");
  const std::uint8_t* payload = data + kHeaderSize;
  if (crc_of(data, payload, payload_size) != crc) {
    throw CodecError("frame blob: checksum mismatch (corrupt data)");
  }
  if (ZSTD_getFrameContentSize(payload, payload_size) != raw_size) {
    throw CodecError("frame blob: zstd frame size does not match header");
  }
  std::vector<std::uint8_t> raw(raw_size);
  const std::size_t got = ZSTD_decompress(raw.data(), raw.size(), payload, payload_size);
  if (ZSTD_isError(got) || got != raw_size) throw CodecError("frame blob: zstd failed");

  const std::uint8_t* mask = raw.data();
  const std::uint8_t* p = raw.data() + (n + 7) / 8;
  std::vector<std::uint32_t> axis[3];
  for (int a = 0; a < 3; ++a) {
    get_planes(p, valid, axis[a]);
    p += 4 * std::size_t{valid};
  }
  DecodedFrame out;
  out.width = width;
  out.height = height;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  out.cloud.xyz.assign(n, Eigen::Vector3f(nan, nan, nan));
  std::int64_t acc[3] = {0, 0, 0};
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(mask[i / 8] & (1u << (i % 8)))) continue;
    if (k >= valid) throw CodecError("frame blob: validity mask does not match point count");
    for (int a = 0; a < 3; ++a) {
      acc[a] += unzigzag(axis[a][k]);
      out.cloud.xyz[i][a] = static_cast<float>(static_cast<double>(acc[a]) * quantum);
    }
    ++k;
  }
  if (k != valid) throw CodecError("frame blob: validity mask does not match point count");
  if (flags & kFlagRgb) {
    out.cloud.rgb.assign(n, 0);
    for (int plane = 0; plane < 3; ++plane) {
      std::uint8_t c = 0;
      for (std::size_t i = 0; i < n; ++i) {
        c = static_cast<std::uint8_t>(c + *p++);
        out.cloud.rgb[i] |= std::uint32_t{c} << (16 - 8 * plane);
      }
    }
  }
  if (flags & kFlagLabel) get_planes(p, n, out.cloud.label);
  return out;
}

}  // namespace metaroom::storage
