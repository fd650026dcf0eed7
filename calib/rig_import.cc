#include "calib/rig_import.h"

#include <pugixml.hpp>
#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>

#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/log.h"
#include "core/option_fields.h"
#include "core/rigid.h"
#include "core/text.h"

namespace legtrack {

namespace {

constexpr EnumName<RigFileFormat> kRigFileFormatNames[] = {
    {RigFileFormat::kAuto, "auto", "by the file name, else its content"},
    {RigFileFormat::kPose2SimToml, "pose2sim_toml", "Anipose / Pose2Sim TOML"},
    {RigFileFormat::kQualisysQca, "qualisys_qca", "Qualisys QTM XML, .qca.txt"},
};

// Qualisys stores focal lengths and principal points in sensor sub-pixels, 64 per pixel.
constexpr double kQualisysSubpixels = 64.0;

std::string Num(double value) { return FormatDouble(value); }

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The rotation read from a file as a rotation: the nearest one when within the tolerance, else an
// InputError at `where` naming `field` and the deviation.
Eigen::Matrix3d CheckedRotation(const Eigen::Matrix3d& m, double tolerance, const std::string& where,
                                const std::string& field) {
  if (!m.allFinite()) ThrowInputError(where, field + " has a value that is not a finite number");
  const double orthogonality = (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  const double det = m.determinant();
  if (orthogonality > tolerance || std::abs(det - 1.0) > tolerance) {
    ThrowInputError(where,
                    field + " is not a rotation: max |R^T R - I| = " + Num(orthogonality) + ", det = " + Num(det) +
                        " (expected an orthonormal matrix with det +1 within " + Num(tolerance) + ")",
                    "check the file's rotation of this camera (rows and columns as written; a mirrored or "
                    "scaled matrix is not a camera pose)");
  }
  return NearestRotation(m);
}

// An image dimension read as a number: a whole, positive number of pixels.
int ImageDimension(double value, const std::string& where, const std::string& field) {
  if (!std::isfinite(value) || value < 1.0 || value > 1e6 || value != std::floor(value)) {
    ThrowInputError(where, field + " = " + Num(value) + ": an image size must be a whole number of pixels >= 1");
  }
  return static_cast<int>(value);
}

void CheckIntrinsics(const Camera& c, const std::string& where) {
  if (!(c.fx > 0.0) || !(c.fy > 0.0) || !std::isfinite(c.fx) || !std::isfinite(c.fy)) {
    ThrowInputError(where, "focal length fx = " + Num(c.fx) + ", fy = " + Num(c.fy) + ": must be positive and finite");
  }
  if (!std::isfinite(c.cx) || !std::isfinite(c.cy)) ThrowInputError(where, "the principal point is not finite");
  if (!c.distortion.ToVector().allFinite()) ThrowInputError(where, "a distortion coefficient is not finite");
  if (!c.cam_from_world.translation.allFinite()) ThrowInputError(where, "the translation is not finite");
}

// ---------------------------------------------------------------------------------------------------
// Anipose / Pose2Sim TOML.

std::string TomlWhere(const std::string& name, const toml::node& node) {
  const toml::source_position begin = node.source().begin;
  if (begin.line == 0) return name;
  return name + ":" + std::to_string(begin.line) + ":" + std::to_string(begin.column);
}

// The numbers of an array (each an integer or a float).
std::vector<double> TomlNumbers(const toml::array& array, const std::string& where, const std::string& field) {
  std::vector<double> out;
  for (const toml::node& element : array) {
    const std::optional<double> value = element.value<double>();
    if (!element.is_number() || !value) ThrowInputError(where, field + " must hold numbers only");
    out.push_back(*value);
  }
  return out;
}

// The array `key` of camera table `table` with `count` numbers (or one of `counts`).
std::vector<double> TomlVector(const toml::table& table, const std::string& key, std::vector<size_t> counts,
                               const std::string& name, const std::string& camera) {
  const std::string where = TomlWhere(name, table) + ": camera '" + camera + "'";
  const toml::node* node = table.get(key);
  if (node == nullptr) {
    ThrowInputError(where, "the key '" + key + "' is missing", "every camera table needs name, size, matrix, "
                                                                "distortions, rotation and translation");
  }
  const std::string at = TomlWhere(name, *node) + ": camera '" + camera + "'";
  const toml::array* array = node->as_array();
  if (array == nullptr) ThrowInputError(at, "'" + key + "' must be an array of numbers");
  std::vector<double> values;
  if (key == "matrix") {  // rows of three
    for (const toml::node& row : *array) {
      const toml::array* r = row.as_array();
      if (r == nullptr || r->size() != 3) ThrowInputError(at, "'matrix' must be 3 rows of 3 numbers");
      for (double v : TomlNumbers(*r, at, "'matrix'")) values.push_back(v);
    }
    if (array->size() != 3) ThrowInputError(at, "'matrix' must be 3 rows of 3 numbers, got " + CountOf(array->size(), "row"));
    return values;
  }
  values = TomlNumbers(*array, at, "'" + key + "'");
  bool ok = false;
  for (size_t n : counts) ok = ok || values.size() == n;
  if (!ok) {
    ThrowInputError(at, "'" + key + "' has " + CountOf(values.size(), "number") + ", expected " +
                            Join(counts, " or ", [](size_t n) { return std::to_string(n); }));
  }
  return values;
}

Camera TomlCamera(const std::string& table_name, const toml::table& table, const std::string& name,
                  const RigImportOptions& options) {
  Camera c;
  c.name = table_name;
  if (const toml::node* n = table.get("name")) {
    const std::optional<std::string> s = n->value<std::string>();
    if (!s || s->empty()) ThrowInputError(TomlWhere(name, *n), "camera table [" + table_name + "]: 'name' must be a non-empty string");
    c.name = *s;
  }
  const std::string where = TomlWhere(name, table) + ": camera '" + c.name + "'";
  if (const toml::node* n = table.get("fisheye")) {
    const std::optional<bool> fisheye = n->value<bool>();
    if (!fisheye) ThrowInputError(TomlWhere(name, *n) + ": camera '" + c.name + "'", "'fisheye' must be true or false");
    if (*fisheye) {
      ThrowInputError(TomlWhere(name, *n) + ": camera '" + c.name + "'",
                      "a fisheye camera (fisheye = true), and legtrack has no fisheye lens model",
                      "calibrate this camera with the pinhole model (Anipose: fisheye = false), or leave it out");
    }
  }
  const std::vector<double> size = TomlVector(table, "size", {2}, name, c.name);
  c.width = ImageDimension(size[0], where, "size[0] (width)");
  c.height = ImageDimension(size[1], where, "size[1] (height)");
  const std::vector<double> k = TomlVector(table, "matrix", {}, name, c.name);
  if (k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0) {
    ThrowInputError(where, "'matrix' must be [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got " +
                               Join(k, ", ", [](double v) { return Num(v); }));
  }
  c.fx = k[0], c.cx = k[2], c.fy = k[4], c.cy = k[5];
  const std::vector<double> d = TomlVector(table, "distortions", {4, 5}, name, c.name);
  c.distortion = {d[0], d[1], d[2], d[3], d.size() == 5 ? d[4] : 0.0};
  const std::vector<double> r = TomlVector(table, "rotation", {3}, name, c.name);
  const std::vector<double> t = TomlVector(table, "translation", {3}, name, c.name);
  const Eigen::Vector3d rotation_vector(r[0], r[1], r[2]);
  if (!rotation_vector.allFinite()) ThrowInputError(where, "'rotation' is not finite");
  c.cam_from_world.rotation = ExpSO3(rotation_vector);
  c.cam_from_world.translation = Eigen::Vector3d(t[0], t[1], t[2]) * options.toml_length_unit_m;
  CheckIntrinsics(c, where);
  return c;
}

std::vector<Camera> ParseToml(const std::string& text, const std::string& name, const RigImportOptions& options) {
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    const toml::source_position at = e.source().begin;
    ThrowInputError(name + ":" + std::to_string(at.line) + ":" + std::to_string(at.column),
                    "TOML syntax error: " + std::string(e.description()),
                    "an Anipose / Pose2Sim calibration is a TOML file with one table per camera");
  }
  std::vector<Camera> cameras;
  for (const auto& [key, node] : root) {
    const toml::table* table = node.as_table();
    if (table == nullptr || table->get("matrix") == nullptr) continue;  // [metadata] and other tables
    cameras.push_back(TomlCamera(std::string(key.str()), *table, name, options));
  }
  return cameras;
}

// ---------------------------------------------------------------------------------------------------
// Qualisys QTM XML (.qca.txt).

// 1-based line of a byte offset into `text`.
int LineOfOffset(const std::string& text, std::ptrdiff_t offset) {
  int line = 1;
  for (std::ptrdiff_t i = 0; i < offset && i < static_cast<std::ptrdiff_t>(text.size()); ++i) {
    if (text[i] == '\n') ++line;
  }
  return line;
}

struct XmlContext {
  const std::string& text;
  const std::string& name;
  std::string Where(const pugi::xml_node& node) const {
    return name + ":" + std::to_string(LineOfOffset(text, node.offset_debug()));
  }
};

// A numeric attribute of `node`; InputError naming the element and attribute when it is missing or
// not a finite number.
double XmlNumber(const XmlContext& xml, const pugi::xml_node& node, const char* attribute, const std::string& camera) {
  const std::string where = xml.Where(node) + ": camera '" + camera + "', <" + node.name() + "> " + attribute;
  const pugi::xml_attribute a = node.attribute(attribute);
  if (!a) ThrowInputError(where, "the attribute is missing", "a QTM calibration export has it on every camera");
  const std::string value = Trim(a.value());
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end != value.c_str() + value.size() || errno == ERANGE || !std::isfinite(v)) {
    ThrowInputError(where, "'" + value + "' is not a finite number");
  }
  return v;
}

pugi::xml_node XmlChild(const XmlContext& xml, const pugi::xml_node& camera_node, const char* child,
                        const std::string& camera) {
  const pugi::xml_node node = camera_node.child(child);
  if (!node) ThrowInputError(xml.Where(camera_node) + ": camera '" + camera + "'", std::string("no <") + child + "> element");
  return node;
}

void QcaPose(const XmlContext& xml, const pugi::xml_node& transform, const std::string& camera,
             const RigImportOptions& options, Camera* c) {
  Eigen::Matrix3d q;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const std::string attribute = "r" + std::to_string(i + 1) + std::to_string(j + 1);
      q(i, j) = XmlNumber(xml, transform, attribute.c_str(), camera);
    }
  }
  const Eigen::Vector3d centre_mm(XmlNumber(xml, transform, "x", camera), XmlNumber(xml, transform, "y", camera),
                                  XmlNumber(xml, transform, "z", camera));
  const std::string where = xml.Where(transform) + ": camera '" + camera + "'";
  // Q maps world directions into QTM's camera frame, whose y and z are opposite OpenCV's: turn it by
  // 180 degrees about x (as Pose2Sim's conversion does; the file comment of rig_import.h).
  const Eigen::Matrix3d R =
      Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal() * CheckedRotation(q, options.rotation_tolerance, where, "<transform> r11..r33");
  c->cam_from_world.rotation = R;
  c->cam_from_world.translation = -R * (centre_mm / 1000.0);
}

void QcaIntrinsics(const XmlContext& xml, const pugi::xml_node& camera_node, const std::string& camera,
                   const RigImportOptions& options, Camera* c) {
  const pugi::xml_node fov = XmlChild(xml, camera_node, "fov_video", camera);
  const double left = XmlNumber(xml, fov, "left", camera), top = XmlNumber(xml, fov, "top", camera);
  const std::string fov_where = xml.Where(fov) + ": camera '" + camera + "'";
  c->width = ImageDimension(XmlNumber(xml, fov, "right", camera) - left + 1.0, fov_where, "<fov_video> right - left + 1");
  c->height = ImageDimension(XmlNumber(xml, fov, "bottom", camera) - top + 1.0, fov_where, "<fov_video> bottom - top + 1");
  const pugi::xml_node in = XmlChild(xml, camera_node, "intrinsic", camera);
  c->fx = XmlNumber(xml, in, "focalLengthU", camera) / kQualisysSubpixels;
  c->fy = XmlNumber(xml, in, "focalLengthV", camera) / kQualisysSubpixels;
  // Sub-pixel coordinates have pixel centres at multiples of 64, as OpenCV has them at integers.
  c->cx = XmlNumber(xml, in, "centerPointU", camera) / kQualisysSubpixels - left;
  c->cy = XmlNumber(xml, in, "centerPointV", camera) / kQualisysSubpixels - top;
  if (in.attribute("skew") && XmlNumber(xml, in, "skew", camera) != 0.0) {
    ThrowInputError(xml.Where(in) + ": camera '" + camera + "', <intrinsic> skew",
                    "a non-zero skew, which the camera model (OpenCV's, no skew) cannot hold");
  }
  // The coefficients as the file has them (default), or divided by 64 as Pose2Sim does
  // (RigImportOptions::qca_distortion_as_pose2sim says why the file's values are the default).
  const double scale = options.qca_distortion_as_pose2sim ? 1.0 / kQualisysSubpixels : 1.0;
  c->distortion.k1 = scale * XmlNumber(xml, in, "radialDistortion1", camera);
  c->distortion.k2 = scale * XmlNumber(xml, in, "radialDistortion2", camera);
  c->distortion.k3 = scale * XmlNumber(xml, in, "radialDistortion3", camera);
  c->distortion.p1 = scale * XmlNumber(xml, in, "tangentalDistortion1", camera);
  c->distortion.p2 = scale * XmlNumber(xml, in, "tangentalDistortion2", camera);
  CheckIntrinsics(*c, xml.Where(in) + ": camera '" + camera + "'");
}

std::vector<Camera> ParseQca(const std::string& text, const std::string& name, const RigImportOptions& options) {
  pugi::xml_document doc;
  const pugi::xml_parse_result parsed = doc.load_buffer(text.data(), text.size());
  if (!parsed) {
    ThrowInputError(name + ":" + std::to_string(LineOfOffset(text, parsed.offset)),
                    std::string("XML syntax error: ") + parsed.description(),
                    "a Qualisys calibration is QTM's XML export (.qca.txt)");
  }
  const XmlContext xml{text, name};
  const pugi::xml_node cameras_node = doc.child("calibration").child("cameras");
  if (!cameras_node) {
    ThrowInputError(name, "no <calibration><cameras> element", "is this a Qualisys QTM calibration export (.qca.txt)?");
  }
  std::vector<Camera> cameras;
  std::vector<std::string> inactive;
  for (const pugi::xml_node& node : cameras_node.children("camera")) {
    Camera c;
    c.name = Trim(node.attribute("serial").value());
    if (c.name.empty()) ThrowInputError(xml.Where(node), "a <camera> without a serial (its name)");
    if (node.attribute("active") && Trim(node.attribute("active").value()) == "0") {
      inactive.push_back(c.name);
      continue;
    }
    const std::string rotation = Trim(node.attribute("viewrotation").value());
    if (!rotation.empty() && rotation != "0") {
      ThrowInputError(xml.Where(node) + ": camera '" + c.name + "', viewrotation",
                      "viewrotation = " + rotation + ": a rotated camera view is not supported",
                      "export the calibration with the view unrotated (viewrotation 0)");
    }
    QcaIntrinsics(xml, node, c.name, options, &c);
    QcaPose(xml, XmlChild(xml, node, "transform", c.name), c.name, options, &c);
    cameras.push_back(c);
  }
  if (!inactive.empty()) {
    LogWarning(name + ": left out " + CountOf(inactive.size(), "inactive camera") + " (active=\"0\"): " + Join(inactive));
  }
  return cameras;
}

std::string WorldDescription(const std::string& name, RigFileFormat format, const RigImportOptions& options) {
  std::ostringstream s;
  s << "imported from " << name;
  if (format == RigFileFormat::kQualisysQca) {
    s << " (Qualisys QTM .qca.txt): the QTM lab frame (z up), positions mm -> m; distortion "
      << (options.qca_distortion_as_pose2sim ? "divided by 64 as Pose2Sim does" : "as in the file");
  } else {
    s << " (Anipose / Pose2Sim TOML): the file's world frame";
    if (options.toml_length_unit_m != 1.0) s << ", translations x " << Num(options.toml_length_unit_m) << " m";
  }
  return s.str();
}

// One entry of RigImportOptions::resize_cameras.
struct CameraResize {
  std::string camera;
  int width = 0, height = 0;
};

CameraResize ParseCameraResize(const std::string& spec) {
  const std::string where = "RigImportOptions.resize_cameras = \"" + spec + "\"";
  const std::string hint = "write NAME=WIDTHxHEIGHT:letterbox, e.g. cam01=1080x1920:letterbox";
  const size_t eq = spec.find('='), x = spec.find('x', eq == std::string::npos ? 0 : eq), colon = spec.find(':');
  if (eq == std::string::npos || eq == 0 || x == std::string::npos || colon == std::string::npos || colon < x) {
    ThrowInputError(where, "not NAME=WIDTHxHEIGHT:MODE", hint);
  }
  const std::string mode = spec.substr(colon + 1);
  if (mode != "letterbox") {
    ThrowInputError(where, "unknown resize mode '" + mode + "' (known: letterbox)", hint);
  }
  CameraResize r;
  r.camera = spec.substr(0, eq);
  auto size = [&](const std::string& text, const char* what) {
    char* end = nullptr;
    const long value = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || value <= 0 || value > 100000) {
      ThrowInputError(where, std::string("the ") + what + " '" + text + "' is not a positive whole number of pixels", hint);
    }
    return static_cast<int>(value);
  };
  r.width = size(spec.substr(eq + 1, x - eq - 1), "width");
  r.height = size(spec.substr(x + 1, colon - x - 1), "height");
  return r;
}

// Applies RigImportOptions::resize_cameras (rig_import.h's file comment) to the cameras read, and
// returns the description of what it did ("" when nothing).
std::string ResizeCameras(const RigImportOptions& options, const std::string& name, std::vector<Camera>* cameras) {
  std::string description;
  std::set<std::string> done;
  for (const std::string& spec : options.resize_cameras) {
    const CameraResize r = ParseCameraResize(spec);
    auto it = std::find_if(cameras->begin(), cameras->end(), [&](const Camera& c) { return c.name == r.camera; });
    std::vector<std::string> names;
    for (const Camera& c : *cameras) names.push_back(c.name);
    if (it == cameras->end()) {
      ThrowInputError("RigImportOptions.resize_cameras = \"" + spec + "\"",
                      "no camera '" + r.camera + "' in " + name + " (its cameras: " + Join(names) + ")",
                      "name one of the file's cameras");
    }
    if (!done.insert(r.camera).second) {
      ThrowInputError("RigImportOptions.resize_cameras = \"" + spec + "\"", "camera '" + r.camera + "' resized twice",
                      "give each camera once");
    }
    Camera& c = *it;
    const double s = std::min(static_cast<double>(r.width) / c.width, static_cast<double>(r.height) / c.height);
    const int pad_left = (r.width - static_cast<int>(std::lround(s * c.width))) / 2;
    const int pad_top = (r.height - static_cast<int>(std::lround(s * c.height))) / 2;
    std::ostringstream what;
    what << c.name << " letterboxed from " << c.width << "x" << c.height << " to " << r.width << "x" << r.height
         << " (scale " << Num(s) << ", padding " << pad_left << " px left and right, " << pad_top
         << " px top and bottom)";
    c.fx *= s;
    c.fy *= s;
    c.cx = s * (c.cx + 0.5) - 0.5 + pad_left;
    c.cy = s * (c.cy + 0.5) - 0.5 + pad_top;
    c.width = r.width;
    c.height = r.height;
    LogInfo(name + ": " + what.str());
    description += "; " + what.str();
  }
  return description;
}

}  // namespace

const char* RigFileFormatToString(RigFileFormat format) { return EnumToName(kRigFileFormatNames, format); }
RigFileFormat StringToRigFileFormat(const std::string& name, const std::string& where) {
  return EnumFromName(kRigFileFormatNames, name, where, "rig file format");
}

void RigImportOptions::Validate() const {
  if (!(toml_length_unit_m > 0.0) || !std::isfinite(toml_length_unit_m)) {
    ThrowInputError("RigImportOptions.toml_length_unit_m = " + Num(toml_length_unit_m),
                    "must be a positive number of metres per file unit");
  }
  if (!(rotation_tolerance > 0.0) || !(rotation_tolerance <= 0.1)) {
    ThrowInputError("RigImportOptions.rotation_tolerance = " + Num(rotation_tolerance), "must be in (0, 0.1]");
  }
  for (const std::string& spec : resize_cameras) ParseCameraResize(spec);
}

void VisitFields(RigImportOptions& o, OptionVisitor& v) {
  VisitChoice(v, {"format", "The file's format: auto (by its name, else its content) | pose2sim_toml | qualisys_qca"},
              &o.format, kRigFileFormatNames, "rig file format");
  v.Field({"qca_distortion_as_pose2sim",
           "Qualisys: divide the distortion coefficients by 64 as Pose2Sim does (default: the file's values)"},
          &o.qca_distortion_as_pose2sim);
  v.Field({"toml_length_unit_m", "TOML: metres per unit of the translations (Anipose: its board's unit)"},
          &o.toml_length_unit_m);
  VisitChoice(v, {"world_frame", "What the file's world frame is: floor (z up, floor z = 0) | target | camera"},
              &o.world_frame, WorldFrameKindToString,
              [](const std::string& name, const std::string& where) { return StringToWorldFrameKind(name, where); },
              {"floor", "target", "camera"});
  v.Field({"rotation_tolerance", "Largest |R^T R - I| entry of a file's rotation (made exact within it)", kNoFlag},
          &o.rotation_tolerance);
  v.Field({"resize_cameras",
           "A camera's videos letterboxed to another size: NAME=WIDTHxHEIGHT:letterbox (uniform scale, equal "
           "borders; calib/rig_import.h), once per camera", "--resize-camera"},
          &o.resize_cameras);
}

RigFileFormat DetectRigFileFormat(const std::string& name, const std::string& text) {
  const std::string lower = Lower(name);
  if (EndsWith(lower, ".toml")) return RigFileFormat::kPose2SimToml;
  if (EndsWith(lower, ".qca.txt") || EndsWith(lower, ".qca") || EndsWith(lower, ".xml")) {
    return RigFileFormat::kQualisysQca;
  }
  const std::string_view start = TrimView(text);
  if (!start.empty() && start.front() == '<') return RigFileFormat::kQualisysQca;
  if (!start.empty() && start.front() == '[') return RigFileFormat::kPose2SimToml;
  ThrowInputError(name, "cannot tell the rig file's format from its name or its first characters",
                  "give --format pose2sim_toml or qualisys_qca");
}

Rig ParseImportedRig(const std::string& text, const std::string& name, const RigImportOptions& options) {
  options.Validate();
  const RigFileFormat format = options.format == RigFileFormat::kAuto ? DetectRigFileFormat(name, text) : options.format;
  Rig rig;
  rig.cameras = format == RigFileFormat::kQualisysQca ? ParseQca(text, name, options) : ParseToml(text, name, options);
  if (rig.cameras.empty()) {
    ThrowInputError(name, "no cameras in the file (read as " + std::string(RigFileFormatToString(format)) + ")",
                    format == RigFileFormat::kQualisysQca ? "a QTM export lists them under <cameras><camera ...>"
                                                          : "each camera is a table with a 'matrix' key");
  }
  std::set<std::string> names;
  for (const Camera& c : rig.cameras) {
    if (!names.insert(c.name).second) {
      ThrowInputError(name, "the camera name '" + c.name + "' is used twice", "camera names must be unique");
    }
  }
  rig.world.kind = options.world_frame;
  rig.world.description = WorldDescription(name, format, options) + ResizeCameras(options, name, &rig.cameras);
  const std::string problem = rig.Validate();
  if (!problem.empty()) ThrowInputError(name, problem);
  return rig;
}

Rig ImportRig(const std::filesystem::path& path, const RigImportOptions& options) {
  options.Validate();
  std::ifstream in(path, std::ios::binary);
  if (!in || std::filesystem::is_directory(path)) {
    ThrowInputError(path.string(), "cannot read the rig file", "check the path given to --from");
  }
  std::ostringstream text;
  text << in.rdbuf();
  return ParseImportedRig(text.str(), path.string(), options);
}

}  // namespace legtrack
