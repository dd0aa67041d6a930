#include "client/cloud_file.hpp"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <fstream>
#include <stdexcept>

namespace metaroom::client {

namespace {

std::string extension(const std::string& path) {
  const auto dot = path.find_last_of('.');
  if (dot == std::string::npos) return "";
  std::string e = path.substr(dot);
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

std::uint32_t rgb_of(const PointCloud& c, std::size_t i) {
  if (!c.has_rgb()) return 0xFFFFFFu;
  return c.rgb[i] & 0xFFFFFFu;
}

}  // namespace

bool is_cloud_file_name(const std::string& path) {
  const auto e = extension(path);
  return e == ".pcd" || e == ".ply";
}

void write_cloud_file(const std::string& path, const PointCloud& cloud) {
  const auto ext = extension(path);
  if (ext != ".pcd" && ext != ".ply")
    throw std::runtime_error("cannot write \"" + path + "\": the extension must be .pcd or .ply");
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error("cannot create \"" + path + "\"");
  const std::size_t n = cloud.size();
  if (ext == ".pcd") {
    const auto& o = cloud.sensor_origin;
    out << "# .PCD v0.7 - Point Cloud Data file format (written by metaroomctl)\n"
        << "VERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
        << "WIDTH " << n << "\nHEIGHT 1\nVIEWPOINT " << o.x() << ' ' << o.y() << ' ' << o.z()
        << " 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
    for (std::size_t i = 0; i < n; ++i) {
      const float xyz[3] = {cloud.xyz[i].x(), cloud.xyz[i].y(), cloud.xyz[i].z()};
      const std::uint32_t rgb = rgb_of(cloud, i);
      float rgb_f;
      std::memcpy(&rgb_f, &rgb, sizeof rgb_f);  // PCL packs rgb into a float
      out.write(reinterpret_cast<const char*>(xyz), sizeof xyz);
      out.write(reinterpret_cast<const char*>(&rgb_f), sizeof rgb_f);
    }
  } else {
    out << "ply\nformat binary_little_endian 1.0\ncomment written by metaroomctl\n"
        << "element vertex " << n << "\nproperty float x\nproperty float y\nproperty float z\n"
        << "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
    for (std::size_t i = 0; i < n; ++i) {
      const float xyz[3] = {cloud.xyz[i].x(), cloud.xyz[i].y(), cloud.xyz[i].z()};
      const std::uint32_t rgb = rgb_of(cloud, i);
      const unsigned char c[3] = {static_cast<unsigned char>(rgb >> 16),
                                  static_cast<unsigned char>(rgb >> 8),
                                  static_cast<unsigned char>(rgb)};
      out.write(reinterpret_cast<const char*>(xyz), sizeof xyz);
      out.write(reinterpret_cast<const char*>(c), sizeof c);
    }
  }
  out.close();
  if (!out) throw std::runtime_error("writing \"" + path + "\" failed");
}

}  // namespace metaroom::client
