#pragma once
// Little-endian byte writing/reading helpers for the blob codecs (internal to storage/).

#include <cstdint>
#include <cstring>
#include <vector>

namespace metaroom::storage::detail {

template <typename T>
inline void put(std::vector<std::uint8_t>& out, T value) {
  const std::size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &value, sizeof(T));  // x86-64 / aarch64: little-endian hosts
}

template <typename T>
inline T get(const std::uint8_t* p) {
  T value;
  std::memcpy(&value, p, sizeof(T));
  return value;
}

inline std::uint32_t zigzag(std::int32_t v) {
  return (static_cast<std::uint32_t>(v) << 1) ^ static_cast<std::uint32_t>(v >> 31);
}
inline std::int32_t unzigzag(std::uint32_t v) {
  return static_cast<std::int32_t>(v >> 1) ^ -static_cast<std::int32_t>(v & 1u);
}

}  // namespace metaroom::storage::detail
