#include "storage/cloud_codec.hpp"

#include "storage/byte_io.hpp"

#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

namespace metaroom::storage {

namespace {

using detail::get;
using detail::put;

constexpr char kMagic[4] = {'M', 'R', 'C', '1'};
constexpr std::uint16_t kVersion = 1;
constexpr std::size_t kHeaderSize = 64;
constexpr std::uint16_t kFlagRgb = 1;
constexpr std::uint16_t kFlagLabel = 2;
constexpr std::uint32_t kAxisBits = 21;
constexpr std::int64_t kAxisMax = (std::int64_t{1} << kAxisBits) - 1;
constexpr std::uint32_t kMaxRawSize = 0x7fffffffu;

// Morton (Z-order) interleave of three 21-bit integers into 63 bits ("magic bits" method).
inline std::uint64_t split3(std::uint64_t x) {
  x &= 0x1fffff;
  x = (x | x << 32) & 0x1f00000000ffffULL;
  x = (x | x << 16) & 0x1f0000ff0000ffULL;
  x = (x | x << 8) & 0x100f00f00f00f00fULL;
  x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
  x = (x | x << 2) & 0x1249249249249249ULL;
  return x;
}
inline std::uint32_t compact3(std::uint64_t x) {
  x &= 0x1249249249249249ULL;
  x = (x ^ (x >> 2)) & 0x10c30c30c30c30c3ULL;
  x = (x ^ (x >> 4)) & 0x100f00f00f00f00fULL;
  x = (x ^ (x >> 8)) & 0x1f0000ff0000ffULL;
  x = (x ^ (x >> 16)) & 0x1f00000000ffffULL;
  x = (x ^ (x >> 32)) & 0x1fffffULL;
  return static_cast<std::uint32_t>(x);
}

inline void put_varint(std::vector<std::uint8_t>& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(static_cast<std::uint8_t>(v | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<std::uint8_t>(v));
}

std::uint32_t crc_of(const std::uint8_t* header, const std::uint8_t* payload, std::size_t n) {
  uLong crc = crc32(0L, Z_NULL, 0);
  crc = crc32_z(crc, header, kHeaderSize - 4);
  crc = crc32_z(crc, payload, n);
  return static_cast<std::uint32_t>(crc);
}

struct Header {
  std::uint16_t version = 0;
  std::uint16_t flags = 0;
  std::uint32_t count = 0;
  double quantum = 0;
  std::int32_t origin[3] = {0, 0, 0};
  float sensor[3] = {0, 0, 0};
  std::uint32_t pos_bytes = 0;
  std::uint32_t raw_size = 0;
  std::uint32_t payload_size = 0;
  std::uint32_t crc = 0;
};

Header parse_header(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr || size < kHeaderSize) {
    throw CodecError("cloud blob truncated: " + std::to_string(size) + " bytes, header needs " +
                     std::to_string(kHeaderSize));
  }
  if (std::memcmp(data, kMagic, 4) != 0) throw CodecError("cloud blob: bad magic (not MRC1)");
  Header h;
  h.version = get<std::uint16_t>(data + 4);
  h.flags = get<std::uint16_t>(data + 6);
  h.count = get<std::uint32_t>(data + 8);
  h.quantum = get<double>(data + 16);
  for (int a = 0; a < 3; ++a) {
    h.origin[a] = get<std::int32_t>(data + 24 + 4 * a);
    h.sensor[a] = get<float>(data + 36 + 4 * a);
  }
  h.pos_bytes = get<std::uint32_t>(data + 48);
  h.raw_size = get<std::uint32_t>(data + 52);
  h.payload_size = get<std::uint32_t>(data + 56);
  h.crc = get<std::uint32_t>(data + 60);
  if (h.version != kVersion) {
    throw CodecError("cloud blob: format version " + std::to_string(h.version) +
                     " not supported (this build reads " + std::to_string(kVersion) + ")");
  }
  if ((h.flags & ~(kFlagRgb | kFlagLabel)) != 0) throw CodecError("cloud blob: unknown flags");
  if (!(std::isfinite(h.quantum) && h.quantum > 0)) throw CodecError("cloud blob: bad quantum");
  if (size - kHeaderSize != h.payload_size) {
    throw CodecError("cloud blob: size " + std::to_string(size) + " does not match header (" +
                     std::to_string(kHeaderSize + std::uint64_t{h.payload_size}) +
                     "): truncated or padded");
  }
  const std::uint64_t expect = std::uint64_t{h.pos_bytes} +
                               std::uint64_t{h.count} * ((h.flags & kFlagRgb) ? 3 : 0) +
                               std::uint64_t{h.count} * ((h.flags & kFlagLabel) ? 4 : 0);
  if (expect != h.raw_size || h.raw_size > kMaxRawSize || h.pos_bytes < h.count ||
      std::uint64_t{h.pos_bytes} > std::uint64_t{h.count} * 10) {
    throw CodecError("cloud blob: inconsistent sizes in header");
  }
  return h;
}

}  // namespace

std::vector<std::uint8_t> encode_cloud(const PointCloud& cloud, const CloudCodecParams& params) {
  if (!(std::isfinite(params.quantum) && params.quantum > 0)) {
    throw CodecError("encode_cloud: quantum must be positive, got " +
                     std::to_string(params.quantum));
  }
  if (!cloud.consistent()) {
    throw CodecError("encode_cloud: rgb/label channels do not match the point count");
  }
  if (cloud.size() > std::numeric_limits<std::uint32_t>::max() / 16) {
    throw CodecError("encode_cloud: too many points (" + std::to_string(cloud.size()) + ")");
  }
  const std::size_t n = cloud.size();
  const bool rgb = params.keep_rgb && cloud.has_rgb();
  const bool label = params.keep_label && cloud.has_label();

  // Quantize; track the per-axis minimum.
  std::vector<std::int64_t> q(3 * n);
  std::int64_t lo[3] = {0, 0, 0};
  std::int64_t hi[3] = {0, 0, 0};
  const double inv = 1.0 / params.quantum;
  for (std::size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      const double v = static_cast<double>(cloud.xyz[i][a]);
      if (!std::isfinite(v)) {
        throw CodecError("encode_cloud: point " + std::to_string(i) +
                         " is not finite (remove NaN/Inf first)");
      }
      const double r = std::nearbyint(v * inv);
      if (std::fabs(r) > 1e15) throw CodecError("encode_cloud: coordinate out of range");
      const auto qi = static_cast<std::int64_t>(r);
      q[3 * i + a] = qi;
      if (i == 0 || qi < lo[a]) lo[a] = qi;
      if (i == 0 || qi > hi[a]) hi[a] = qi;
    }
  }
  for (int a = 0; a < 3; ++a) {
    if (hi[a] - lo[a] > kAxisMax || lo[a] < std::numeric_limits<std::int32_t>::min() ||
        lo[a] > std::numeric_limits<std::int32_t>::max()) {
      throw CodecError("encode_cloud: cloud extent exceeds 2^21 quanta on an axis");
    }
  }

  std::vector<std::pair<std::uint64_t, std::uint32_t>> order(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t code = split3(static_cast<std::uint64_t>(q[3 * i] - lo[0])) |
                               (split3(static_cast<std::uint64_t>(q[3 * i + 1] - lo[1])) << 1) |
                               (split3(static_cast<std::uint64_t>(q[3 * i + 2] - lo[2])) << 2);
    order[i] = {code, static_cast<std::uint32_t>(i)};
  }
  std::sort(order.begin(), order.end());

  std::vector<std::uint8_t> raw;
  raw.reserve(n * (4 + (rgb ? 3 : 0) + (label ? 4 : 0)));
  std::uint64_t prev = 0;
  for (const auto& [code, idx] : order) {
    put_varint(raw, code - prev);
    prev = code;
  }
  const auto pos_bytes = static_cast<std::uint32_t>(raw.size());
  if (rgb) {
    // Colour: G, R-G, B-G (decorrelates the channels), each delta-coded along the Morton order,
    // as three byte planes.
    const std::size_t at = raw.size();
    raw.resize(at + 3 * n);
    std::uint8_t* pg = raw.data() + at;
    std::uint8_t* pr = pg + n;
    std::uint8_t* pb = pr + n;
    std::uint8_t lg = 0, lr = 0, lb = 0;
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t c = cloud.rgb[order[k].second];
      const auto g = static_cast<std::uint8_t>(c >> 8);
      const auto r = static_cast<std::uint8_t>((c >> 16) - g);
      const auto b = static_cast<std::uint8_t>(c - g);
      pg[k] = static_cast<std::uint8_t>(g - lg);
      pr[k] = static_cast<std::uint8_t>(r - lr);
      pb[k] = static_cast<std::uint8_t>(b - lb);
      lg = g;
      lr = r;
      lb = b;
    }
  }
  if (label) {
    for (int shift = 0; shift < 32; shift += 8) {
      for (const auto& o : order)
        raw.push_back(static_cast<std::uint8_t>(cloud.label[o.second] >> shift));
    }
  }

  std::vector<std::uint8_t> out(kHeaderSize + ZSTD_compressBound(raw.size()));
  const std::size_t z = ZSTD_compress(out.data() + kHeaderSize, out.size() - kHeaderSize,
                                      raw.data(), raw.size(), params.zstd_level);
  if (ZSTD_isError(z)) throw CodecError(std::string("encode_cloud: zstd: ") + ZSTD_getErrorName(z));
  out.resize(kHeaderSize + z);

  std::vector<std::uint8_t> h;
  h.reserve(kHeaderSize);
  h.insert(h.end(), kMagic, kMagic + 4);
  put<std::uint16_t>(h, kVersion);
  put<std::uint16_t>(h,
                     static_cast<std::uint16_t>((rgb ? kFlagRgb : 0) | (label ? kFlagLabel : 0)));
  put<std::uint32_t>(h, static_cast<std::uint32_t>(n));
  put<std::uint32_t>(h, 0);
  put<double>(h, params.quantum);
  for (int a = 0; a < 3; ++a) put<std::int32_t>(h, static_cast<std::int32_t>(lo[a]));
  for (int a = 0; a < 3; ++a) put<float>(h, cloud.sensor_origin[a]);
  put<std::uint32_t>(h, pos_bytes);
  put<std::uint32_t>(h, static_cast<std::uint32_t>(raw.size()));
  put<std::uint32_t>(h, static_cast<std::uint32_t>(z));
  put<std::uint32_t>(h, 0);
  std::memcpy(out.data(), h.data(), kHeaderSize);
  const std::uint32_t crc = crc_of(out.data(), out.data() + kHeaderSize, z);
  std::memcpy(out.data() + 60, &crc, 4);
  return out;
}

CloudBlobInfo peek_cloud(const std::uint8_t* data, std::size_t size) {
  const Header h = parse_header(data, size);
  CloudBlobInfo info;
  info.version = h.version;
  info.count = h.count;
  info.has_rgb = (h.flags & kFlagRgb) != 0;
  info.has_label = (h.flags & kFlagLabel) != 0;
  info.quantum = h.quantum;
  info.sensor_origin = Eigen::Vector3f(h.sensor[0], h.sensor[1], h.sensor[2]);
  return info;
}

PointCloud decode_cloud(const std::uint8_t* data, std::size_t size) {
  const Header h = parse_header(data, size);
  const std::uint8_t* payload = data + kHeaderSize;
  if (crc_of(data, payload, h.payload_size) != h.crc) {
    throw CodecError("cloud blob: checksum mismatch (corrupt data)");
  }
  const unsigned long long content = ZSTD_getFrameContentSize(payload, h.payload_size);
  if (content != h.raw_size) throw CodecError("cloud blob: zstd frame size does not match header");
  std::vector<std::uint8_t> raw(h.raw_size);
  const std::size_t got = ZSTD_decompress(raw.data(), raw.size(), payload, h.payload_size);
  if (ZSTD_isError(got) || got != h.raw_size) {
    throw CodecError(std::string("cloud blob: zstd: ") +
                     (ZSTD_isError(got) ? ZSTD_getErrorName(got) : "short output"));
  }

  const std::size_t n = h.count;
  PointCloud cloud;
  cloud.sensor_origin = Eigen::Vector3f(h.sensor[0], h.sensor[1], h.sensor[2]);
  cloud.xyz.resize(n);
  const double qd = h.quantum;
  const double ox = h.origin[0];
  const double oy = h.origin[1];
  const double oz = h.origin[2];
  const std::uint8_t* p = raw.data();
  const std::uint8_t* end = raw.data() + h.pos_bytes;
  std::uint64_t code = 0;
  for (std::size_t i = 0; i < n; ++i) {
    std::uint64_t delta = 0;
    if (end - p >= 10) {
      // Fast path: at most 10 bytes per varint, no per-byte bound check needed.
      std::uint64_t b = *p++;
      delta = b & 0x7f;
      int shift = 7;
      while (b & 0x80) {
        if (shift > 63) throw CodecError("cloud blob: bad varint");
        b = *p++;
        delta |= (b & 0x7f) << shift;
        shift += 7;
      }
    } else {
      int shift = 0;
      while (true) {
        if (p >= end || shift > 63) throw CodecError("cloud blob: position stream truncated");
        const std::uint64_t b = *p++;
        delta |= (b & 0x7f) << shift;
        shift += 7;
        if (!(b & 0x80)) break;
      }
    }
    code += delta;
    cloud.xyz[i] = Eigen::Vector3f(static_cast<float>((ox + compact3(code)) * qd),
                                   static_cast<float>((oy + compact3(code >> 1)) * qd),
                                   static_cast<float>((oz + compact3(code >> 2)) * qd));
  }
  if (p != end || (code >> 63) != 0) throw CodecError("cloud blob: position stream malformed");
  if (h.flags & kFlagRgb) {
    cloud.rgb.resize(n);
    const std::uint8_t* pg = p;
    const std::uint8_t* pr = p + n;
    const std::uint8_t* pb = p + 2 * n;
    std::uint8_t g = 0, r = 0, b = 0;
    for (std::size_t i = 0; i < n; ++i) {  // one pass: each colour is written once
      g = static_cast<std::uint8_t>(g + pg[i]);
      r = static_cast<std::uint8_t>(r + pr[i]);
      b = static_cast<std::uint8_t>(b + pb[i]);
      cloud.rgb[i] = (std::uint32_t{static_cast<std::uint8_t>(r + g)} << 16) |
                     (std::uint32_t{g} << 8) | std::uint32_t{static_cast<std::uint8_t>(b + g)};
    }
    p += 3 * n;
  }
  if (h.flags & kFlagLabel) {
    cloud.label.resize(n);
    const std::uint8_t* p0 = p;
    for (std::size_t i = 0; i < n; ++i) {
      cloud.label[i] = std::uint32_t{p0[i]} | (std::uint32_t{p0[n + i]} << 8) |
                       (std::uint32_t{p0[2 * n + i]} << 16) | (std::uint32_t{p0[3 * n + i]} << 24);
    }
  }
  return cloud;
}

}  // namespace metaroom::storage
