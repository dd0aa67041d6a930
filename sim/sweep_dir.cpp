#include "sim/sweep_dir.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

namespace metaroom {

namespace fs = std::filesystem;
using nlohmann::json;

// ---------------------------------------------------------------------------------------------
// Class and shape names.

const char* to_string(ObjectClass c) {
  switch (c) {
    case ObjectClass::Structure:
      return "structure";
    case ObjectClass::Static:
      return "static";
    case ObjectClass::SemiDynamic:
      return "semi_dynamic";
    case ObjectClass::Dynamic:
      return "dynamic";
    case ObjectClass::Outside:
      return "outside";
  }
  return "static";
}

std::optional<ObjectClass> parse_object_class(const std::string& s) {
  for (ObjectClass c : {ObjectClass::Structure, ObjectClass::Static, ObjectClass::SemiDynamic,
                        ObjectClass::Dynamic, ObjectClass::Outside}) {
    if (s == to_string(c)) return c;
  }
  return std::nullopt;
}

const char* to_string(Shape s) {
  switch (s) {
    case Shape::Box:
      return "box";
    case Shape::Cylinder:
      return "cylinder";
    case Shape::Sphere:
      return "sphere";
  }
  return "box";
}

std::optional<Shape> parse_shape(const std::string& s) {
  for (Shape v : {Shape::Box, Shape::Cylinder, Shape::Sphere}) {
    if (s == to_string(v)) return v;
  }
  return std::nullopt;
}

const GtObject* GroundTruth::find(std::uint32_t id) const {
  for (const GtObject& o : objects) {
    if (o.id == id) return &o;
  }
  return nullptr;
}

// ---------------------------------------------------------------------------------------------
// Transforms.

std::vector<double> to_row_major(const Eigen::Isometry3d& T) {
  std::vector<double> m(16);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) m[static_cast<std::size_t>(r * 4 + c)] = T.matrix()(r, c);
  }
  return m;
}

Eigen::Isometry3d from_row_major(const std::vector<double>& m, const std::string& what) {
  if (m.size() != 16) {
    throw SweepDirError(what + ": expected 16 numbers (row-major 4x4), got " +
                        std::to_string(m.size()));
  }
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      const double v = m[static_cast<std::size_t>(r * 4 + c)];
      if (!std::isfinite(v)) throw SweepDirError(what + ": non-finite entry");
      M(r, c) = v;
    }
  }
  if (std::abs(M(3, 0)) > 1e-9 || std::abs(M(3, 1)) > 1e-9 || std::abs(M(3, 2)) > 1e-9 ||
      std::abs(M(3, 3) - 1.0) > 1e-9) {
    throw SweepDirError(what + ": last row must be 0 0 0 1");
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-4 ||
      R.determinant() < 0.0) {
    throw SweepDirError(what + ": not a rigid transform (rotation is not orthonormal)");
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.matrix() = M;
  return T;
}

namespace {

// ---------------------------------------------------------------------------------------------
// Validated JSON access: every error names the file and the key path.

struct Ctx {
  std::string file;  // e.g. ".../sweep.json"
  [[noreturn]] void fail(const std::string& key, const std::string& msg) const {
    throw SweepDirError(file + ": " + key + ": " + msg);
  }
};

const json& need(const Ctx& ctx, const json& obj, const std::string& path, const char* key) {
  if (!obj.is_object()) ctx.fail(path, "expected an object");
  auto it = obj.find(key);
  if (it == obj.end()) ctx.fail(path.empty() ? key : path + "." + key, "missing");
  return *it;
}

std::string key_path(const std::string& path, const char* key) {
  return path.empty() ? std::string(key) : path + "." + key;
}

std::string get_string(const Ctx& ctx, const json& obj, const std::string& path, const char* key,
                       bool allow_empty = false) {
  const json& v = need(ctx, obj, path, key);
  if (!v.is_string()) ctx.fail(key_path(path, key), "expected a string");
  std::string s = v.get<std::string>();
  if (!allow_empty && s.empty()) ctx.fail(key_path(path, key), "must not be empty");
  return s;
}

std::int64_t get_int(const Ctx& ctx, const json& obj, const std::string& path, const char* key) {
  const json& v = need(ctx, obj, path, key);
  if (!v.is_number_integer()) ctx.fail(key_path(path, key), "expected an integer");
  return v.get<std::int64_t>();
}

double get_number(const Ctx& ctx, const json& obj, const std::string& path, const char* key) {
  const json& v = need(ctx, obj, path, key);
  if (!v.is_number()) ctx.fail(key_path(path, key), "expected a number");
  const double d = v.get<double>();
  if (!std::isfinite(d)) ctx.fail(key_path(path, key), "must be finite");
  return d;
}

bool get_bool(const Ctx& ctx, const json& obj, const std::string& path, const char* key,
              bool fallback) {
  auto it = obj.find(key);
  if (it == obj.end()) return fallback;
  if (!it->is_boolean()) ctx.fail(key_path(path, key), "expected true or false");
  return it->get<bool>();
}

std::vector<double> get_numbers(const Ctx& ctx, const json& v, const std::string& path,
                                std::size_t n) {
  if (!v.is_array() || v.size() != n) {
    ctx.fail(path, "expected an array of " + std::to_string(n) + " numbers");
  }
  std::vector<double> out;
  out.reserve(n);
  for (const json& e : v) {
    if (!e.is_number()) ctx.fail(path, "expected an array of " + std::to_string(n) + " numbers");
    out.push_back(e.get<double>());
  }
  return out;
}

Eigen::Isometry3d get_transform(const Ctx& ctx, const json& obj, const std::string& path,
                                const char* key) {
  const std::string p = key_path(path, key);
  const std::vector<double> m = get_numbers(ctx, need(ctx, obj, path, key), p, 16);
  try {
    return from_row_major(m, p);
  } catch (const SweepDirError& e) {
    throw SweepDirError(ctx.file + ": " + e.what());
  }
}

Eigen::Vector3d get_vec3(const Ctx& ctx, const json& obj, const std::string& path,
                         const char* key) {
  const std::string p = key_path(path, key);
  const std::vector<double> v = get_numbers(ctx, need(ctx, obj, path, key), p, 3);
  for (double d : v) {
    if (!std::isfinite(d)) ctx.fail(p, "must be finite");
  }
  return {v[0], v[1], v[2]};
}

json load_json(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    throw SweepDirError(file.string() + ": cannot open (" +
                        (fs::exists(file) ? "not readable" : "no such file") + ")");
  }
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return json::parse(ss.str());
  } catch (const json::parse_error& e) {
    throw SweepDirError(file.string() + ": malformed JSON: " + e.what());
  }
}

// Writes through a temporary file and renames, so a reader never sees half a file.
void write_file_atomically(const fs::path& file, const std::string& bytes) {
  const fs::path tmp = file.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw SweepDirError(tmp.string() + ": cannot open for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) throw SweepDirError(tmp.string() + ": write failed");
  }
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) throw SweepDirError(file.string() + ": cannot rename into place: " + ec.message());
}

// ---------------------------------------------------------------------------------------------
// Sweep JSON.

json intrinsics_json(const Intrinsics& k) {
  return json{{"fx", k.fx}, {"fy", k.fy},       {"cx", k.cx},
              {"cy", k.cy}, {"width", k.width}, {"height", k.height}};
}

Intrinsics parse_intrinsics(const Ctx& ctx, const json& obj, const std::string& path) {
  Intrinsics k;
  k.fx = get_number(ctx, obj, path, "fx");
  k.fy = get_number(ctx, obj, path, "fy");
  k.cx = get_number(ctx, obj, path, "cx");
  k.cy = get_number(ctx, obj, path, "cy");
  const std::int64_t w = get_int(ctx, obj, path, "width");
  const std::int64_t h = get_int(ctx, obj, path, "height");
  if (k.fx <= 0.0 || k.fy <= 0.0) ctx.fail(path, "fx and fy must be positive");
  if (w <= 0 || h <= 0 || w > 16384 || h > 16384) {
    ctx.fail(path, "width and height must be in 1..16384");
  }
  k.width = static_cast<int>(w);
  k.height = static_cast<int>(h);
  if (k.cx < -0.5 || k.cx > k.width - 0.5 || k.cy < -0.5 || k.cy > k.height - 0.5) {
    ctx.fail(path, "principal point (cx, cy) must lie inside the image");
  }
  return k;
}

json detection_json(const Detection& d) {
  return json{{"class", d.class_name}, {"x_min", d.x_min}, {"y_min", d.y_min},
              {"x_max", d.x_max},      {"y_max", d.y_max}, {"score", d.score}};
}

Detection parse_detection(const Ctx& ctx, const json& obj, const std::string& path,
                          const Intrinsics& k) {
  Detection d;
  d.class_name = get_string(ctx, obj, path, "class");
  auto px = [&](const char* key) {
    const std::int64_t v = get_int(ctx, obj, path, key);
    return static_cast<int>(std::clamp<std::int64_t>(v, -1, 1 << 20));
  };
  d.x_min = px("x_min");
  d.y_min = px("y_min");
  d.x_max = px("x_max");
  d.y_max = px("y_max");
  d.score = get_number(ctx, obj, path, "score");
  if (d.x_min < 0 || d.y_min < 0 || d.x_max >= k.width || d.y_max >= k.height) {
    ctx.fail(path, "box lies outside the image");
  }
  if (d.x_min > d.x_max || d.y_min > d.y_max) ctx.fail(path, "box has min > max");
  if (d.score < 0.0 || d.score > 1.0) ctx.fail(key_path(path, "score"), "must be in [0, 1]");
  return d;
}

// ---------------------------------------------------------------------------------------------
// Ground-truth JSON.

json part_json(const GtPart& p) {
  return json{{"shape", to_string(p.shape)},
              {"T_object_part", to_row_major(p.T_object_part)},
              {"size", {p.size.x(), p.size.y(), p.size.z()}},
              {"rgb", p.rgb}};
}

json object_json(const GtObject& o) {
  json parts = json::array();
  for (const GtPart& p : o.parts) parts.push_back(part_json(p));
  return json{{"id", o.id},
              {"kind", o.kind},
              {"class", to_string(o.cls)},
              {"detector_class", o.detector_class},
              {"pickable", o.pickable},
              {"present", o.present},
              {"moved", o.moved},
              {"appeared", o.appeared},
              {"moves_so_far", o.moves_so_far},
              {"carried", o.carried},
              {"introduced", o.introduced},
              {"anomaly", o.anomaly},
              {"T_map_object", to_row_major(o.T_map_object)},
              {"box_center", {o.box_center.x(), o.box_center.y(), o.box_center.z()}},
              {"box_size", {o.box_size.x(), o.box_size.y(), o.box_size.z()}},
              {"parts", parts}};
}

json anomaly_json(const GtAnomaly& a) {
  return json{{"type", a.type},
              {"object_id", a.object_id},
              {"room", a.room},
              {"observation", a.observation},
              {"note", a.note}};
}

json ground_truth_json(const GroundTruth& gt) {
  json frames = json::array();
  for (const GtFrame& f : gt.frames) {
    frames.push_back(json{{"file", f.file},
                          {"T_map_camera", to_row_major(f.T_map_camera)},
                          {"T_map_base", to_row_major(f.T_map_base)},
                          {"detection_ids", f.detection_ids}});
  }
  json objects = json::array();
  for (const GtObject& o : gt.objects) objects.push_back(object_json(o));
  json anomalies = json::array();
  for (const GtAnomaly& a : gt.anomalies) anomalies.push_back(anomaly_json(a));
  return json{{"format", "metaroom-gt"},
              {"version", 1},
              {"scenario", gt.scenario},
              {"seed", gt.seed},
              {"room", gt.room},
              {"sweep_id", gt.sweep_id},
              {"observation", gt.observation},
              {"T_map_base", to_row_major(gt.T_map_base)},
              {"T_map_base_estimate", to_row_major(gt.T_map_base_estimate)},
              {"frames", frames},
              {"objects", objects},
              {"anomalies", anomalies}};
}

std::uint32_t get_u32(const Ctx& ctx, const json& obj, const std::string& path, const char* key) {
  const std::int64_t v = get_int(ctx, obj, path, key);
  if (v < 0 || v > std::numeric_limits<std::uint32_t>::max()) {
    ctx.fail(key_path(path, key), "must be in 0..4294967295");
  }
  return static_cast<std::uint32_t>(v);
}

GtObject parse_object(const Ctx& ctx, const json& o, const std::string& path) {
  GtObject g;
  g.id = get_u32(ctx, o, path, "id");
  if (g.id == 0) ctx.fail(key_path(path, "id"), "0 is reserved for \"no object\"");
  g.kind = get_string(ctx, o, path, "kind");
  const std::string cls = get_string(ctx, o, path, "class");
  auto c = parse_object_class(cls);
  if (!c) {
    ctx.fail(key_path(path, "class"),
             "unknown class \"" + cls +
                 "\" (expected structure, static, semi_dynamic, dynamic or outside)");
  }
  g.cls = *c;
  if (o.contains("detector_class")) {
    g.detector_class = get_string(ctx, o, path, "detector_class", true);
  }
  g.pickable = get_bool(ctx, o, path, "pickable", false);
  g.present = get_bool(ctx, o, path, "present", false);
  g.moved = get_bool(ctx, o, path, "moved", false);
  g.appeared = get_bool(ctx, o, path, "appeared", false);
  g.carried = get_bool(ctx, o, path, "carried", false);
  g.introduced = get_bool(ctx, o, path, "introduced", false);
  if (o.contains("moves_so_far")) {
    g.moves_so_far = static_cast<int>(get_int(ctx, o, path, "moves_so_far"));
  }
  if (o.contains("anomaly")) g.anomaly = get_string(ctx, o, path, "anomaly", true);
  g.T_map_object = get_transform(ctx, o, path, "T_map_object");
  g.box_center = get_vec3(ctx, o, path, "box_center");
  g.box_size = get_vec3(ctx, o, path, "box_size");
  if (g.box_size.minCoeff() < 0.0) ctx.fail(key_path(path, "box_size"), "must be >= 0");
  if (o.contains("parts")) {
    const json& parts = o["parts"];
    if (!parts.is_array()) ctx.fail(key_path(path, "parts"), "expected an array");
    for (std::size_t i = 0; i < parts.size(); ++i) {
      const std::string pp = path + ".parts[" + std::to_string(i) + "]";
      GtPart p;
      const std::string shape = get_string(ctx, parts[i], pp, "shape");
      auto s = parse_shape(shape);
      if (!s) ctx.fail(pp + ".shape", "unknown shape \"" + shape + "\"");
      p.shape = *s;
      p.T_object_part = get_transform(ctx, parts[i], pp, "T_object_part");
      p.size = get_vec3(ctx, parts[i], pp, "size");
      if (p.size.minCoeff() <= 0.0) ctx.fail(pp + ".size", "must be > 0");
      p.rgb = get_u32(ctx, parts[i], pp, "rgb");
      g.parts.push_back(p);
    }
  }
  return g;
}

// ---------------------------------------------------------------------------------------------
// PCD.

const pcl::PCLPointField* find_field(const pcl::PCLPointCloud2& blob, const char* name) {
  for (const auto& f : blob.fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

std::size_t datatype_size(std::uint8_t t) {
  switch (t) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return 1;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16:
      return 2;
    case pcl::PCLPointField::INT32:
    case pcl::PCLPointField::UINT32:
    case pcl::PCLPointField::FLOAT32:
      return 4;
    case pcl::PCLPointField::FLOAT64:
      return 8;
    default:
      return 0;
  }
}

// Reads an integer-typed scalar (label) of any width as uint32.
std::uint32_t read_uint(const std::uint8_t* p, std::uint8_t type) {
  switch (type) {
    case pcl::PCLPointField::INT8:
    case pcl::PCLPointField::UINT8:
      return *p;
    case pcl::PCLPointField::INT16:
    case pcl::PCLPointField::UINT16: {
      std::uint16_t v;
      std::memcpy(&v, p, 2);
      return v;
    }
    case pcl::PCLPointField::FLOAT32: {
      float v;
      std::memcpy(&v, p, 4);
      return std::isfinite(v) && v >= 0.0f ? static_cast<std::uint32_t>(v) : 0u;
    }
    default: {
      std::uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
  }
}

// PCL's reader trusts the header (a file of garbage can crash it), so the header is checked
// here first: the fields, sizes and counts must agree, WIDTH x HEIGHT = POINTS, and the data
// must be at least as long as the header promises.
void check_pcd_header(const fs::path& file) {
  const std::string name = file.string();
  std::ifstream in(file, std::ios::binary);
  if (!in) throw SweepDirError(name + ": cannot open");
  std::vector<std::string> fields;
  std::vector<long> sizes, counts;
  std::vector<std::string> types;
  long width = -1, height = -1, points = -1;
  std::string data, line;
  std::size_t header_bytes = 0;
  for (int n = 0; n < 64 && data.empty() && std::getline(in, line); ++n) {
    header_bytes += line.size() + 1;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    auto numbers = [&](std::vector<long>& out) {
      long v;
      while (ls >> v) out.push_back(v);
    };
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS") {
      std::string f;
      while (ls >> f) fields.push_back(f);
    } else if (key == "SIZE") {
      numbers(sizes);
    } else if (key == "TYPE") {
      std::string t;
      while (ls >> t) types.push_back(t);
    } else if (key == "COUNT") {
      numbers(counts);
    } else if (key == "WIDTH") {
      ls >> width;
    } else if (key == "HEIGHT") {
      ls >> height;
    } else if (key == "POINTS") {
      ls >> points;
    } else if (key == "DATA") {
      ls >> data;
    } else {
      throw SweepDirError(name + ": not a PCD file (unexpected header line \"" +
                          line.substr(0, 40) + "\")");
    }
  }
  if (data.empty()) throw SweepDirError(name + ": not a PCD file (no DATA line)");
  if (data != "ascii" && data != "binary" && data != "binary_compressed") {
    throw SweepDirError(name + ": unknown PCD DATA type \"" + data + "\"");
  }
  if (fields.empty() || sizes.size() != fields.size() || types.size() != fields.size() ||
      (!counts.empty() && counts.size() != fields.size())) {
    throw SweepDirError(name + ": PCD header FIELDS, SIZE, TYPE and COUNT disagree");
  }
  if (width <= 0 || height <= 0 || width > (1 << 20) || height > (1 << 20)) {
    throw SweepDirError(name + ": PCD header needs positive WIDTH and HEIGHT");
  }
  if (points >= 0 && points != width * height) {
    throw SweepDirError(name + ": PCD POINTS is not WIDTH x HEIGHT");
  }
  long point_bytes = 0;
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const long c = counts.empty() ? 1 : counts[i];
    if (c <= 0 || (sizes[i] != 1 && sizes[i] != 2 && sizes[i] != 4 && sizes[i] != 8)) {
      throw SweepDirError(name + ": PCD field " + fields[i] + " has a bad SIZE or COUNT");
    }
    point_bytes += sizes[i] * c;
  }
  const auto file_bytes = static_cast<long long>(fs::file_size(file));
  const long long need = data == "binary" ? static_cast<long long>(width) * height * point_bytes
                         : data == "binary_compressed" ? 8
                                                       : 0;
  if (file_bytes - static_cast<long long>(header_bytes) < need) {
    throw SweepDirError(name + ": PCD data is shorter than WIDTH x HEIGHT points (truncated)");
  }
}

}  // namespace

PcdCloud read_pcd(const fs::path& file) {
  const std::string name = file.string();
  if (!fs::is_regular_file(file)) throw SweepDirError(name + ": no such file");
  check_pcd_header(file);
  pcl::PCLPointCloud2 blob;
  Eigen::Vector4f origin;
  Eigen::Quaternionf orientation;
  int version = 0;
  pcl::PCDReader reader;
  if (reader.read(name, blob, origin, orientation, version) < 0) {
    throw SweepDirError(name + ": not a readable PCD file (bad header or truncated data)");
  }
  const std::uint64_t n = static_cast<std::uint64_t>(blob.width) * blob.height;
  if (n == 0) throw SweepDirError(name + ": PCD has no points");
  if (blob.point_step == 0 || blob.data.size() < n * static_cast<std::uint64_t>(blob.point_step) ||
      blob.row_step < blob.width * blob.point_step) {
    throw SweepDirError(name + ": PCD data is shorter than WIDTH x HEIGHT points");
  }
  const pcl::PCLPointField* fx = find_field(blob, "x");
  const pcl::PCLPointField* fy = find_field(blob, "y");
  const pcl::PCLPointField* fz = find_field(blob, "z");
  if (!fx || !fy || !fz) throw SweepDirError(name + ": PCD lacks field x, y or z");
  for (const pcl::PCLPointField* f : {fx, fy, fz}) {
    if (f->datatype != pcl::PCLPointField::FLOAT32) {
      throw SweepDirError(name + ": field " + f->name + " must be of type F (float32)");
    }
  }
  const pcl::PCLPointField* frgb = find_field(blob, "rgb");
  if (!frgb) frgb = find_field(blob, "rgba");
  if (frgb && datatype_size(frgb->datatype) != 4) {
    throw SweepDirError(name + ": field " + frgb->name + " must be 4 bytes");
  }
  const pcl::PCLPointField* flabel = find_field(blob, "label");
  if (flabel && (datatype_size(flabel->datatype) == 0 || datatype_size(flabel->datatype) > 4)) {
    throw SweepDirError(name + ": field label must be an integer of at most 4 bytes");
  }
  for (const pcl::PCLPointField* f : {fx, fy, fz, frgb, flabel}) {
    if (f && f->offset + datatype_size(f->datatype) > blob.point_step) {
      throw SweepDirError(name + ": field " + f->name + " lies outside the point");
    }
  }

  PcdCloud out;
  out.width = static_cast<int>(blob.width);
  out.height = static_cast<int>(blob.height);
  PointCloud& c = out.cloud;
  c.xyz.resize(n);
  if (frgb) c.rgb.resize(n);
  if (flabel) c.label.resize(n);
  c.sensor_origin = origin.head<3>();
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < blob.height; ++r) {
    const std::uint8_t* row = blob.data.data() + static_cast<std::size_t>(r) * blob.row_step;
    for (std::uint32_t col = 0; col < blob.width; ++col, ++i) {
      const std::uint8_t* p = row + static_cast<std::size_t>(col) * blob.point_step;
      float x, y, z;
      std::memcpy(&x, p + fx->offset, 4);
      std::memcpy(&y, p + fy->offset, 4);
      std::memcpy(&z, p + fz->offset, 4);
      c.xyz[i] = Eigen::Vector3f(x, y, z);
      if (frgb) {
        std::uint32_t v;
        std::memcpy(&v, p + frgb->offset, 4);
        c.rgb[i] = v & 0x00FFFFFFu;
      }
      if (flabel) c.label[i] = read_uint(p + flabel->offset, flabel->datatype);
    }
  }
  return out;
}

void write_pcd(const fs::path& file, const PointCloud& cloud, int width, int height) {
  if (width <= 0 || height <= 0 ||
      cloud.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height)) {
    throw SweepDirError(file.string() + ": cloud has " + std::to_string(cloud.size()) +
                        " points, expected width x height = " + std::to_string(width) + " x " +
                        std::to_string(height));
  }
  if (!cloud.consistent()) throw SweepDirError(file.string() + ": cloud channels differ in size");
  const std::size_t n = cloud.size();
  std::ostringstream header;
  header << "# .PCD v0.7 - Point Cloud Data file format\n"
         << "VERSION 0.7\nFIELDS x y z rgb label\nSIZE 4 4 4 4 4\nTYPE F F F F U\n"
         << "COUNT 1 1 1 1 1\nWIDTH " << width << "\nHEIGHT " << height
         << "\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  std::string bytes = header.str();
  const std::size_t head = bytes.size();
  bytes.resize(head + n * 20);
  char* p = bytes.data() + head;
  for (std::size_t i = 0; i < n; ++i, p += 20) {
    std::memcpy(p, cloud.xyz[i].data(), 12);
    const std::uint32_t rgb = cloud.has_rgb() ? cloud.rgb[i] : 0u;
    const std::uint32_t label = cloud.has_label() ? cloud.label[i] : 0u;
    std::memcpy(p + 12, &rgb, 4);
    std::memcpy(p + 16, &label, 4);
  }
  write_file_atomically(file, bytes);
}

// ---------------------------------------------------------------------------------------------
// Sweep directories.

Sweep read_sweep_dir(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw SweepDirError(dir.string() + ": not a directory");
  const fs::path file = dir / "sweep.json";
  const json j = load_json(file);
  const Ctx ctx{file.string()};
  if (!j.is_object()) ctx.fail("(top level)", "expected an object");
  Sweep s;
  s.room = get_string(ctx, j, "", "room");
  s.robot = get_string(ctx, j, "", "robot");
  s.sweep_id = get_string(ctx, j, "", "sweep_id");
  s.start_ns = get_int(ctx, j, "", "start_ns");
  const json& frames = need(ctx, j, "", "frames");
  if (!frames.is_array()) ctx.fail("frames", "expected an array");
  if (frames.empty()) ctx.fail("frames", "a sweep needs at least one frame");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string path = "frames[" + std::to_string(i) + "]";
    const json& fj = frames[i];
    Frame f;
    const std::string pcd = get_string(ctx, fj, path, "file");
    const fs::path pcd_path(pcd);
    if (pcd_path.is_absolute() || pcd.find("..") != std::string::npos) {
      ctx.fail(path + ".file", "must be a plain file name inside the sweep directory");
    }
    f.stamp_ns = get_int(ctx, fj, path, "stamp_ns");
    f.T_map_camera = get_transform(ctx, fj, path, "T_map_camera");
    f.intrinsics = parse_intrinsics(ctx, need(ctx, fj, path, "intrinsics"), path + ".intrinsics");
    if (fj.contains("detections")) {
      const json& dets = fj["detections"];
      if (!dets.is_array()) ctx.fail(path + ".detections", "expected an array");
      for (std::size_t d = 0; d < dets.size(); ++d) {
        f.detections.push_back(parse_detection(
            ctx, dets[d], path + ".detections[" + std::to_string(d) + "]", f.intrinsics));
      }
    }
    if (fj.contains("odometry")) {
      const json& oj = fj["odometry"];
      Odometry o;
      o.T_odom_base = get_transform(ctx, oj, path + ".odometry", "T_odom_base");
      o.stamp_ns = get_int(ctx, oj, path + ".odometry", "stamp_ns");
      f.odometry = o;
    }
    PcdCloud pc;
    try {
      pc = read_pcd(dir / pcd_path);
    } catch (const SweepDirError& e) {
      ctx.fail(path + ".file", e.what());
    }
    if (pc.width != f.intrinsics.width || pc.height != f.intrinsics.height) {
      ctx.fail(path, "frame " + pcd + " is " + std::to_string(pc.width) + "x" +
                         std::to_string(pc.height) + " but intrinsics say " +
                         std::to_string(f.intrinsics.width) + "x" +
                         std::to_string(f.intrinsics.height));
    }
    f.width = pc.width;
    f.height = pc.height;
    f.cloud_camera = std::move(pc.cloud);
    f.cloud_camera.sensor_origin = Eigen::Vector3f::Zero();  // camera frame: the optical centre
    s.frames.push_back(std::move(f));
  }
  return s;
}

bool has_ground_truth(const fs::path& dir) { return fs::is_regular_file(dir / "gt.json"); }

GroundTruth read_ground_truth(const fs::path& dir) {
  const fs::path file = dir / "gt.json";
  const json j = load_json(file);
  const Ctx ctx{file.string()};
  if (!j.is_object()) ctx.fail("(top level)", "expected an object");
  GroundTruth gt;
  gt.scenario = get_string(ctx, j, "", "scenario");
  const json& seed = need(ctx, j, "", "seed");
  if (!seed.is_number_unsigned() && !(seed.is_number_integer() && seed.get<std::int64_t>() >= 0)) {
    ctx.fail("seed", "expected a non-negative integer");
  }
  gt.seed = seed.get<std::uint64_t>();
  gt.room = get_string(ctx, j, "", "room");
  gt.sweep_id = get_string(ctx, j, "", "sweep_id");
  gt.observation = static_cast<int>(get_int(ctx, j, "", "observation"));
  gt.T_map_base = get_transform(ctx, j, "", "T_map_base");
  gt.T_map_base_estimate = get_transform(ctx, j, "", "T_map_base_estimate");
  const json& frames = need(ctx, j, "", "frames");
  if (!frames.is_array()) ctx.fail("frames", "expected an array");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string path = "frames[" + std::to_string(i) + "]";
    GtFrame f;
    f.file = get_string(ctx, frames[i], path, "file");
    f.T_map_camera = get_transform(ctx, frames[i], path, "T_map_camera");
    f.T_map_base = get_transform(ctx, frames[i], path, "T_map_base");
    if (frames[i].contains("detection_ids")) {
      const json& ids = frames[i]["detection_ids"];
      if (!ids.is_array()) ctx.fail(path + ".detection_ids", "expected an array");
      for (const json& id : ids) {
        if (!id.is_number_unsigned()) ctx.fail(path + ".detection_ids", "expected object ids");
        f.detection_ids.push_back(id.get<std::uint32_t>());
      }
    }
    gt.frames.push_back(f);
  }
  const json& objects = need(ctx, j, "", "objects");
  if (!objects.is_array()) ctx.fail("objects", "expected an array");
  for (std::size_t i = 0; i < objects.size(); ++i) {
    gt.objects.push_back(parse_object(ctx, objects[i], "objects[" + std::to_string(i) + "]"));
    for (std::size_t k = 0; k + 1 < gt.objects.size(); ++k) {
      if (gt.objects[k].id == gt.objects.back().id) {
        ctx.fail("objects[" + std::to_string(i) + "].id",
                 "duplicate id " + std::to_string(gt.objects.back().id));
      }
    }
  }
  if (j.contains("anomalies")) {
    const json& an = j["anomalies"];
    if (!an.is_array()) ctx.fail("anomalies", "expected an array");
    for (std::size_t i = 0; i < an.size(); ++i) {
      const std::string path = "anomalies[" + std::to_string(i) + "]";
      GtAnomaly a;
      a.type = get_string(ctx, an[i], path, "type");
      a.object_id = get_u32(ctx, an[i], path, "object_id");
      a.room = get_string(ctx, an[i], path, "room");
      a.observation = static_cast<int>(get_int(ctx, an[i], path, "observation"));
      a.note = get_string(ctx, an[i], path, "note", true);
      gt.anomalies.push_back(a);
    }
  }
  return gt;
}

void write_ground_truth(const fs::path& dir, const GroundTruth& gt) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw SweepDirError(dir.string() + ": cannot create directory: " + ec.message());
  write_file_atomically(dir / "gt.json", ground_truth_json(gt).dump(1) + "\n");
}

void write_sweep_dir(const fs::path& dir, const Sweep& sweep, const GroundTruth* gt) {
  if (sweep.room.empty() || sweep.robot.empty() || sweep.sweep_id.empty()) {
    throw SweepDirError(dir.string() + ": sweep needs room, robot and sweep_id");
  }
  if (sweep.frames.empty() || sweep.frames.size() > 1000) {
    throw SweepDirError(dir.string() + ": sweep needs 1..1000 frames");
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw SweepDirError(dir.string() + ": cannot create directory: " + ec.message());
  json frames = json::array();
  for (std::size_t i = 0; i < sweep.frames.size(); ++i) {
    const Frame& f = sweep.frames[i];
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%03zu.pcd", i);
    write_pcd(dir / name, f.cloud_camera, f.width, f.height);
    json fj{{"file", name},
            {"stamp_ns", f.stamp_ns},
            {"T_map_camera", to_row_major(f.T_map_camera)},
            {"intrinsics", intrinsics_json(f.intrinsics)}};
    if (!f.detections.empty()) {
      json dets = json::array();
      for (const Detection& d : f.detections) dets.push_back(detection_json(d));
      fj["detections"] = dets;
    }
    if (f.odometry) {
      fj["odometry"] = json{{"T_odom_base", to_row_major(f.odometry->T_odom_base)},
                            {"stamp_ns", f.odometry->stamp_ns}};
    }
    frames.push_back(fj);
  }
  const json j{{"format", "metaroom-sweep"},
               {"version", 1},
               {"room", sweep.room},
               {"robot", sweep.robot},
               {"sweep_id", sweep.sweep_id},
               {"start_ns", sweep.start_ns},
               {"frames", frames}};
  if (gt) write_ground_truth(dir, *gt);
  // sweep.json last: a directory with a sweep.json is complete.
  write_file_atomically(dir / "sweep.json", j.dump(1) + "\n");
}

std::vector<fs::path> list_sweep_dirs(const fs::path& root) {
  if (!fs::is_directory(root)) throw SweepDirError(root.string() + ": not a directory");
  std::vector<fs::path> rooms;
  for (const auto& e : fs::directory_iterator(root)) {
    if (e.is_directory()) rooms.push_back(e.path());
  }
  std::sort(rooms.begin(), rooms.end());
  std::vector<fs::path> out;
  for (const fs::path& r : rooms) {
    std::vector<fs::path> sweeps;
    for (const auto& e : fs::directory_iterator(r)) {
      if (e.is_directory() && fs::is_regular_file(e.path() / "sweep.json")) {
        sweeps.push_back(e.path());
      }
    }
    std::sort(sweeps.begin(), sweeps.end());
    out.insert(out.end(), sweeps.begin(), sweeps.end());
  }
  return out;
}

}  // namespace metaroom
