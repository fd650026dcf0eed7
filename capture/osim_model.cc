#include "capture/osim_model.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <numbers>
#include <optional>
#include <pugixml.hpp>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "capture/marker_set.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/hash.h"
#include "core/joints.h"
#include "core/text.h"

namespace legtrack {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kDeg = std::numbers::pi / 180.0;

// Ours from OpenSim's axes: (x, -z, y) (x forward, y left, z up from X forward, Y up, Z right).
Matrix3d OursFromOpenSim() {
  Matrix3d a;
  a << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  return a;
}

const Matrix3d kMirror = Vector3d(1.0, -1.0, 1.0).asDiagonal();

// The anatomical direction of each joint's axis on the right side, in our pelvis frame at the zero
// pose, that gives core/joints.h's signs (a positive angle about it: thigh forward, thigh toward the
// midline, internal rotation, knee flexion, dorsiflexion, inversion). Left: -M a.
struct AnatomicalAxis {
  const char* joint;  // without the side suffix
  Vector3d right;
};
const AnatomicalAxis kAnatomicalAxes[] = {
    {"hip_flexion", Vector3d(0, -1, 0)}, {"hip_adduction", Vector3d(1, 0, 0)},
    {"hip_rotation", Vector3d(0, 0, 1)}, {"knee_angle", Vector3d(0, 1, 0)},
    {"ankle_angle", Vector3d(0, -1, 0)}, {"subtalar_angle", Vector3d(1, 0, 0)},
};

Vector3d AnatomicalDirection(const std::string& joint) {
  const bool left = joint.size() > 2 && joint.substr(joint.size() - 2) == "_l";
  const std::string base = joint.substr(0, joint.size() - 2);
  for (const auto& a : kAnatomicalAxes) {
    if (base == a.joint) return left ? Vector3d(-(kMirror * a.right)) : a.right;
  }
  LEGTRACK_CHECK(false) << "no anatomical axis for " << joint;
  return Vector3d::Zero();
}

Matrix3d BodyFixedXYZ(const Vector3d& angles) {
  return (Eigen::AngleAxisd(angles.x(), Vector3d::UnitX()) * Eigen::AngleAxisd(angles.y(), Vector3d::UnitY()) *
          Eigen::AngleAxisd(angles.z(), Vector3d::UnitZ()))
      .toRotationMatrix();
}

Matrix3d AxisAngle(const Vector3d& unit_axis, double angle) {
  return Eigen::AngleAxisd(angle, unit_axis).toRotationMatrix();
}

// ---------------------------------------------------------------------------------------------
// The XML document with line numbers for messages.

class Document {
 public:
  Document(const std::filesystem::path& path) : Document(path, ReadFileToString(path)) {}
  // The file's text already read (`path` names it in messages).
  Document(const std::filesystem::path& path, std::string text) : file_(path.string()), text_(std::move(text)) {
    for (size_t i = 0; i < text_.size(); ++i) {
      if (text_[i] == '\n') line_starts_.push_back(i + 1);
    }
    const pugi::xml_parse_result result = doc_.load_buffer(text_.data(), text_.size(), pugi::parse_default);
    if (!result) {
      ThrowInputError(At(result.offset), std::string("malformed XML: ") + result.description(),
                      "Is this an OpenSim .osim file?");
    }
  }

  const pugi::xml_document& doc() const { return doc_; }
  const std::string& file() const { return file_; }
  const std::string& text() const { return text_; }

  // "file:line:column" of a byte offset.
  std::string At(ptrdiff_t offset) const {
    const auto it = std::upper_bound(line_starts_.begin(), line_starts_.end(), static_cast<size_t>(offset));
    const size_t line = static_cast<size_t>(it - line_starts_.begin());  // 1-based: starts <= offset
    const size_t column = static_cast<size_t>(offset) - line_starts_[line - 1];
    return file_ + ":" + std::to_string(line) + ":" + std::to_string(column + 1);
  }
  int Line(const pugi::xml_node& node) const {
    const auto it = std::upper_bound(line_starts_.begin(), line_starts_.end(), static_cast<size_t>(node.offset_debug()));
    return static_cast<int>(it - line_starts_.begin());
  }
  // "file:line (<Element name='x'>)".
  std::string Where(const pugi::xml_node& node) const {
    std::string s = file_ + ":" + std::to_string(Line(node)) + " (<" + node.name();
    if (const char* name = node.attribute("name").value(); *name) s += std::string(" name='") + name + "'";
    return s + ">)";
  }

 private:
  std::string file_;
  std::string text_;
  std::vector<size_t> line_starts_{0};
  pugi::xml_document doc_;
};

std::vector<double> ParseNumbers(const Document& d, const pugi::xml_node& node) {
  std::vector<double> values;
  const char* s = node.child_value();
  char* end = nullptr;
  while (true) {
    while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r') ++s;
    if (!*s) break;
    const double v = std::strtod(s, &end);
    if (end == s || !std::isfinite(v)) ThrowInputError(d.Where(node), std::string("not a number list: '") + node.child_value() + "'");
    values.push_back(v);
    s = end;
  }
  return values;
}

// A required child with n numbers (n < 0: any count).
std::vector<double> Numbers(const Document& d, const pugi::xml_node& parent, const char* child, int n) {
  const pugi::xml_node c = parent.child(child);
  if (!c) ThrowInputError(d.Where(parent), std::string("missing <") + child + ">");
  std::vector<double> v = ParseNumbers(d, c);
  if (n >= 0 && static_cast<int>(v.size()) != n) {
    ThrowInputError(d.Where(c), "expected " + std::to_string(n) + " numbers, found " + std::to_string(v.size()));
  }
  return v;
}

Vector3d Vec3(const Document& d, const pugi::xml_node& parent, const char* child, bool required = true) {
  if (!parent.child(child)) {
    if (required) ThrowInputError(d.Where(parent), std::string("missing <") + child + ">");
    return Vector3d::Zero();
  }
  const std::vector<double> v = Numbers(d, parent, child, 3);
  return Vector3d(v[0], v[1], v[2]);
}

std::string Trimmed(const char* s) {
  std::string t(s);
  const size_t a = t.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return "";
  const size_t b = t.find_last_not_of(" \t\r\n");
  return t.substr(a, b - a + 1);
}

// "/bodyset/femur_r", "../femur_r_offset", "femur_r" -> the last path component.
std::string LastComponent(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

// ---------------------------------------------------------------------------------------------
// Functions of one coordinate.

struct Function {
  enum class Kind { kConstant, kLinear, kPolynomial, kSpline, kMultiplier };
  Kind kind = Kind::kConstant;
  double value = 0.0;                 // constant
  std::vector<double> coefficients;   // linear: slope, intercept; polynomial: highest power first
  OsimSpline spline;
  double scale = 1.0;                 // multiplier
  std::shared_ptr<Function> inner;    // multiplier

  double Value(double x) const {
    switch (kind) {
      case Kind::kConstant: return value;
      case Kind::kLinear: return coefficients[0] * x + coefficients[1];
      case Kind::kPolynomial: {
        double y = 0.0;
        for (double c : coefficients) y = y * x + c;
        return y;
      }
      case Kind::kSpline: return spline.Value(x);
      case Kind::kMultiplier: return scale * inner->Value(x);
    }
    return 0.0;
  }
  double Derivative(double x) const {
    switch (kind) {
      case Kind::kConstant: return 0.0;
      case Kind::kLinear: return coefficients[0];
      case Kind::kPolynomial: {
        double y = 0.0;
        const size_t n = coefficients.size();
        for (size_t i = 0; i + 1 < n; ++i) y = y * x + static_cast<double>(n - 1 - i) * coefficients[i];
        return y;
      }
      case Kind::kSpline: return spline.Derivative(x);
      case Kind::kMultiplier: return scale * inner->Derivative(x);
    }
    return 0.0;
  }
  // True for an affine function: slope and intercept.
  bool Affine(double* slope, double* intercept) const {
    switch (kind) {
      case Kind::kConstant: *slope = 0.0; *intercept = value; return true;
      case Kind::kLinear: *slope = coefficients[0]; *intercept = coefficients[1]; return true;
      case Kind::kPolynomial: {
        const size_t n = coefficients.size();
        for (size_t i = 0; i + 2 < n; ++i) {
          if (coefficients[i] != 0.0) return false;
        }
        *slope = n >= 2 ? coefficients[n - 2] : 0.0;
        *intercept = n >= 1 ? coefficients[n - 1] : 0.0;
        return true;
      }
      case Kind::kSpline: return false;
      case Kind::kMultiplier:
        if (!inner->Affine(slope, intercept)) return false;
        *slope *= scale;
        *intercept *= scale;
        return true;
    }
    return false;
  }
};

Function ParseFunction(const Document& d, const pugi::xml_node& node);

// The function element of a TransformAxis or MultiplierFunction: 4.x `<SimmSpline name="function">`
// or a `<function>` wrapper around one (3.x, and 4.x inside MultiplierFunction).
pugi::xml_node FunctionElement(const Document& d, const pugi::xml_node& parent) {
  for (pugi::xml_node c = parent.first_child(); c; c = c.next_sibling()) {
    if (c.type() != pugi::node_element) continue;
    const std::string name = c.name();
    if (name == "coordinates" || name == "axis" || name == "scale") continue;
    if (name == "function") {
      for (pugi::xml_node f = c.first_child(); f; f = f.next_sibling()) {
        if (f.type() == pugi::node_element) return f;
      }
      ThrowInputError(d.Where(c), "empty <function>");
    }
    return c;
  }
  ThrowInputError(d.Where(parent), "missing function", "Expected e.g. <LinearFunction> or <SimmSpline>");
}

Function ParseFunction(const Document& d, const pugi::xml_node& node) {
  Function f;
  const std::string type = node.name();
  if (type == "Constant") {
    f.kind = Function::Kind::kConstant;
    f.value = Numbers(d, node, "value", 1)[0];
  } else if (type == "LinearFunction") {
    f.kind = Function::Kind::kLinear;
    f.coefficients = Numbers(d, node, "coefficients", 2);
  } else if (type == "PolynomialFunction") {
    f.kind = Function::Kind::kPolynomial;
    f.coefficients = Numbers(d, node, "coefficients", -1);
    if (f.coefficients.empty()) ThrowInputError(d.Where(node), "no coefficients");
  } else if (type == "SimmSpline" || type == "NaturalCubicSpline") {
    f.kind = Function::Kind::kSpline;
    f.spline = OsimSpline(Numbers(d, node, "x", -1), Numbers(d, node, "y", -1), d.Where(node));
  } else if (type == "MultiplierFunction") {
    f.kind = Function::Kind::kMultiplier;
    f.scale = node.child("scale") ? Numbers(d, node, "scale", 1)[0] : 1.0;
    f.inner = std::make_shared<Function>(ParseFunction(d, FunctionElement(d, node)));
  } else {
    ThrowInputError(d.Where(node), "function type '" + type + "' is not read",
                    "Supported: Constant, LinearFunction, PolynomialFunction, SimmSpline, NaturalCubicSpline, "
                    "MultiplierFunction");
  }
  return f;
}

// Nimble's reading of a function (OsimFunctionReading::kNimble): polynomial coefficients taken lowest
// power first, i.e. the list reversed in our highest-first evaluation; also inside multipliers.
// Returns the number of polynomials changed.
int ToNimbleReading(Function* f) {
  if (f->kind == Function::Kind::kPolynomial) {
    std::reverse(f->coefficients.begin(), f->coefficients.end());
    return 1;
  }
  if (f->kind == Function::Kind::kMultiplier) {
    auto inner = std::make_shared<Function>(*f->inner);  // not shared with other copies
    const int n = ToNimbleReading(inner.get());
    f->inner = std::move(inner);
    return n;
  }
  return 0;
}

// ---------------------------------------------------------------------------------------------
// The model as read.

struct TransformAxis {
  bool rotation = true;
  Vector3d axis = Vector3d::UnitZ();  // unit, joint parent frame
  std::string coordinate;             // "" for a constant
  Function function;
};

struct Coordinate {
  std::string name;
  std::string joint;
  double default_value = 0.0;
  double lower = 0.0, upper = 0.0;
  bool locked = false;
};

struct Joint {
  std::string name, type;
  std::string where;  // file:line (<Type name='...'>)
  bool read = false;  // a type we read (else only frames and names)
  std::string parent_body, child_body;
  Rigid3d parent_offset;  // parent body from the joint's parent frame
  Rigid3d child_offset;   // child body from the joint's child frame
  std::vector<TransformAxis> axes;
  std::vector<std::string> coordinates;
};

struct Marker {
  std::string name, body;
  Vector3d location = Vector3d::Zero();
  bool fixed = true;  // <fixed>; absent: true (OpenSim's default is false, but a file that omits it says nothing)
};

struct OsimModel {
  std::string name;
  int version = 0;
  std::vector<std::string> body_order;
  std::map<std::string, double> body_mass;
  std::map<std::string, Joint> joints_by_child;  // child body -> joint
  std::vector<std::string> joint_order;          // child bodies in file order
  std::map<std::string, Coordinate> coordinates;
  std::vector<Marker> markers;
  bool has_constraints = false;

  bool HasBody(const std::string& b) const { return body_mass.count(b) > 0; }
};

using CoordinateValues = std::map<std::string, double>;

double CoordinateValue(const CoordinateValues& q, const std::string& name) {
  const auto it = q.find(name);
  return it == q.end() ? 0.0 : it->second;
}

// parent frame from child frame of a joint at coordinates q (others 0).
Rigid3d JointMotion(const Joint& j, const CoordinateValues& q) {
  Matrix3d r = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();
  for (const TransformAxis& a : j.axes) {
    const double v = a.function.Value(a.coordinate.empty() ? 0.0 : CoordinateValue(q, a.coordinate));
    if (a.rotation) {
      r = r * AxisAngle(a.axis, v);
    } else {
      t += v * a.axis;
    }
  }
  return Rigid3d(r, t);
}

// parent body from child body.
Rigid3d ParentFromChild(const Joint& j, const CoordinateValues& q) {
  return j.parent_offset * JointMotion(j, q) * j.child_offset.Inverse();
}

void ReadCoordinates(const Document& d, const pugi::xml_node& joint_node, const std::string& joint, OsimModel* m,
                     std::vector<std::string>* names) {
  std::vector<pugi::xml_node> nodes;
  for (pugi::xml_node c : joint_node.child("coordinates").children("Coordinate")) nodes.push_back(c);
  for (pugi::xml_node c : joint_node.child("CoordinateSet").child("objects").children("Coordinate")) nodes.push_back(c);
  for (const pugi::xml_node& c : nodes) {
    Coordinate coord;
    coord.name = c.attribute("name").value();
    if (coord.name.empty()) ThrowInputError(d.Where(c), "coordinate without a name");
    coord.joint = joint;
    if (c.child("default_value")) coord.default_value = Numbers(d, c, "default_value", 1)[0];
    if (c.child("range")) {
      const std::vector<double> r = Numbers(d, c, "range", 2);
      coord.lower = r[0];
      coord.upper = r[1];
    }
    coord.locked = Trimmed(c.child_value("locked")) == "true";
    if (m->coordinates.count(coord.name)) ThrowInputError(d.Where(c), "coordinate '" + coord.name + "' defined twice");
    m->coordinates[coord.name] = coord;
    names->push_back(coord.name);
  }
}

// A joint element (CustomJoint, PinJoint, ... ) of either layout. `child_body` is known in 3.x (the
// enclosing Body).
Joint ReadJoint(const Document& d, const pugi::xml_node& node, const std::string& child_body_3x, OsimModel* m) {
  Joint j;
  j.name = node.attribute("name").value();
  j.type = node.name();
  j.where = d.Where(node);
  const bool layout3 = !child_body_3x.empty();
  if (layout3) {
    j.child_body = child_body_3x;
    j.parent_body = Trimmed(node.child_value("parent_body"));
    if (j.parent_body.empty()) ThrowInputError(j.where, "missing <parent_body>");
    j.parent_offset = Rigid3d(BodyFixedXYZ(Vec3(d, node, "orientation_in_parent", false)),
                              Vec3(d, node, "location_in_parent", false));
    j.child_offset = Rigid3d(BodyFixedXYZ(Vec3(d, node, "orientation", false)), Vec3(d, node, "location", false));
  } else {
    // 4.x: sockets naming frames owned by the joint, or bodies / ground directly.
    std::map<std::string, pugi::xml_node> frames;
    for (pugi::xml_node f : node.child("frames").children()) {
      if (f.type() == pugi::node_element) frames[f.attribute("name").value()] = f;
    }
    auto resolve = [&](const char* socket, std::string* body, Rigid3d* body_from_frame) {
      const pugi::xml_node s = node.child(socket);
      if (!s) ThrowInputError(j.where, std::string("missing <") + socket + ">");
      std::string name = LastComponent(Trimmed(s.child_value()));
      Rigid3d x;
      for (int depth = 0; depth < 8; ++depth) {
        const auto it = frames.find(name);
        if (it == frames.end()) break;
        const pugi::xml_node f = it->second;
        x = Rigid3d(BodyFixedXYZ(Vec3(d, f, "orientation", false)), Vec3(d, f, "translation", false)) * x;
        name = LastComponent(Trimmed(f.child_value("socket_parent")));
        if (name.empty()) ThrowInputError(d.Where(f), "missing <socket_parent>");
      }
      *body = name;
      *body_from_frame = x;
    };
    resolve("socket_parent_frame", &j.parent_body, &j.parent_offset);
    resolve("socket_child_frame", &j.child_body, &j.child_offset);
  }
  ReadCoordinates(d, node, j.name, m, &j.coordinates);

  if (j.type == "CustomJoint") {
    j.read = true;
    const pugi::xml_node st = node.child("SpatialTransform");
    if (!st) ThrowInputError(j.where, "missing <SpatialTransform>");
    const char* names[6] = {"rotation1", "rotation2", "rotation3", "translation1", "translation2", "translation3"};
    for (int i = 0; i < 6; ++i) {
      pugi::xml_node ta = st.find_child_by_attribute("TransformAxis", "name", names[i]);
      if (!ta) ThrowInputError(d.Where(st), std::string("missing <TransformAxis name='") + names[i] + "'>");
      TransformAxis a;
      a.rotation = i < 3;
      const Vector3d axis = Vec3(d, ta, "axis");
      if (!(axis.norm() > 1e-9)) ThrowInputError(d.Where(ta), "zero axis");
      a.axis = axis.normalized();
      std::istringstream coords(ta.child_value("coordinates"));
      std::string c;
      std::vector<std::string> list;
      while (coords >> c) list.push_back(c);
      if (list.size() > 1) {
        ThrowInputError(d.Where(ta), "a function of " + std::to_string(list.size()) + " coordinates is not read");
      }
      if (!list.empty()) a.coordinate = list[0];
      a.function = ParseFunction(d, FunctionElement(d, ta));
      j.axes.push_back(std::move(a));
    }
  } else if (j.type == "PinJoint") {
    j.read = true;
    if (j.coordinates.size() != 1) ThrowInputError(j.where, "a PinJoint needs one coordinate");
    TransformAxis a;
    a.rotation = true;
    a.axis = Vector3d::UnitZ();
    a.coordinate = j.coordinates[0];
    a.function.kind = Function::Kind::kLinear;
    a.function.coefficients = {1.0, 0.0};
    j.axes.push_back(a);
  } else if (j.type == "WeldJoint") {
    j.read = true;
  }
  return j;
}

OsimModel ReadModel(const Document& d) {
  OsimModel m;
  const pugi::xml_node root = d.doc().child("OpenSimDocument");
  if (!root) ThrowInputError(d.file(), "no <OpenSimDocument> element", "Is this an OpenSim .osim file?");
  m.version = root.attribute("Version").as_int(0);
  const pugi::xml_node model = root.child("Model");
  if (!model) ThrowInputError(d.Where(root), "no <Model> element");
  m.name = model.attribute("name").value();
  m.body_mass["ground"] = 0.0;
  for (pugi::xml_node b : model.child("BodySet").child("objects").children("Body")) {
    const std::string name = b.attribute("name").value();
    if (name.empty()) ThrowInputError(d.Where(b), "body without a name");
    if (m.body_mass.count(name) && name != "ground") ThrowInputError(d.Where(b), "body '" + name + "' defined twice");
    m.body_mass[name] = b.child("mass") ? Numbers(d, b, "mass", 1)[0] : 0.0;
    if (name != "ground") m.body_order.push_back(name);
    // 3.x: the joint to the parent inside the body.
    for (pugi::xml_node jn : b.child("Joint").children()) {
      if (jn.type() != pugi::node_element) continue;
      Joint j = ReadJoint(d, jn, name, &m);
      m.joint_order.push_back(j.child_body);
      m.joints_by_child[j.child_body] = std::move(j);
    }
  }
  for (pugi::xml_node jn : model.child("JointSet").child("objects").children()) {
    if (jn.type() != pugi::node_element) continue;
    Joint j = ReadJoint(d, jn, "", &m);
    if (m.joints_by_child.count(j.child_body)) {
      ThrowInputError(j.where, "body '" + j.child_body + "' is the child of two joints");
    }
    m.joint_order.push_back(j.child_body);
    m.joints_by_child[j.child_body] = std::move(j);
  }
  for (pugi::xml_node mk : model.child("MarkerSet").child("objects").children("Marker")) {
    Marker marker;
    marker.name = mk.attribute("name").value();
    std::string body = Trimmed(mk.child_value("socket_parent_frame"));
    if (body.empty()) body = Trimmed(mk.child_value("body"));
    marker.body = LastComponent(body);
    if (marker.body.empty()) ThrowInputError(d.Where(mk), "marker without a body");
    marker.location = Vec3(d, mk, "location");
    const std::string fixed = Trimmed(mk.child_value("fixed"));
    marker.fixed = !(fixed == "false" || fixed == "0");
    m.markers.push_back(marker);
  }
  for (pugi::xml_node c : model.child("ConstraintSet").child("objects").children()) {
    if (c.type() == pugi::node_element) m.has_constraints = true;
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// Building the leg model.

struct SegmentBuild {
  std::string name, body;
  int parent = -1;
  // Our segment frame S: parallel to the body, origin at the joint centre, in body coordinates.
  Vector3d origin_in_body = Vector3d::Zero();
  Matrix3d pelvis_from_segment_rotation = Matrix3d::Identity();  // ours, zero pose
  Vector3d origin_in_pelvis = Vector3d::Zero();                  // ours, zero pose
  std::map<std::string, Rigid3d> body_from_welded;               // OpenSim coordinates
};

// Least-squares fixed axis (direction a, point c, in the parent segment's frame, OpenSim axes) for a
// one-coordinate joint: target(q, p) = motion(q) p over the samples.
struct AxisFit {
  Vector3d axis, centre;
  std::vector<double> proximal_deviation, distal_deviation, further_deviation;
};

AxisFit FitFixedAxis(const std::vector<double>& q_samples, const std::vector<Rigid3d>& parent_from_child,
                     const std::vector<Vector3d>& points, const Vector3d& axis0, const Vector3d& centre0) {
  const Rigid3d& x0 = parent_from_child[0];  // the sample at q = 0 comes first
  const int n = static_cast<int>(q_samples.size()), np = static_cast<int>(points.size());
  std::vector<Vector3d> rest(np);
  for (int k = 0; k < np; ++k) rest[k] = x0 * points[k];
  auto residuals = [&](const Vector3d& a, const Vector3d& c) {
    Eigen::VectorXd r(3 * n * np);
    for (int i = 0; i < n; ++i) {
      const Matrix3d rot = AxisAngle(a, q_samples[i]);
      for (int k = 0; k < np; ++k) {
        r.segment<3>(3 * (i * np + k)) = c + rot * (rest[k] - c) - parent_from_child[i] * points[k];
      }
    }
    return r;
  };
  Vector3d a = axis0.normalized(), c = centre0;
  Eigen::VectorXd r = residuals(a, c);
  double cost = r.squaredNorm(), lambda = 1e-6;
  for (int iter = 0; iter < 100; ++iter) {
    // Tangent basis of the axis; parameters (u, v, dc).
    Vector3d e1 = a.unitOrthogonal(), e2 = a.cross(e1);
    auto apply = [&](const Eigen::Matrix<double, 5, 1>& p, Vector3d* a2, Vector3d* c2) {
      *a2 = (a + p[0] * e1 + p[1] * e2).normalized();
      *c2 = c + p.tail<3>();
    };
    Eigen::MatrixXd J(r.size(), 5);
    constexpr double h = 1e-7;
    for (int k = 0; k < 5; ++k) {
      Eigen::Matrix<double, 5, 1> p = Eigen::Matrix<double, 5, 1>::Zero();
      p[k] = h;
      Vector3d ap, cp, am, cm;
      apply(p, &ap, &cp);
      apply(-p, &am, &cm);
      J.col(k) = (residuals(ap, cp) - residuals(am, cm)) / (2 * h);
    }
    const Eigen::Matrix<double, 5, 5> JtJ = J.transpose() * J;
    const Eigen::Matrix<double, 5, 1> Jtr = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 20 && !improved; ++tries) {
      Eigen::Matrix<double, 5, 5> A = JtJ;
      A.diagonal().array() += lambda * (JtJ.diagonal().array() + 1e-12);
      const Eigen::Matrix<double, 5, 1> step = -A.ldlt().solve(Jtr);
      Vector3d a2, c2;
      apply(step, &a2, &c2);
      const Eigen::VectorXd r2 = residuals(a2, c2);
      if (r2.squaredNorm() < cost) {
        const double gain = cost - r2.squaredNorm();
        a = a2;
        c = c2;
        r = r2;
        cost = r.squaredNorm();
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
        if (gain < 1e-16 * (1 + cost)) iter = 1000;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  // The point along the axis is free: take the one nearest the initial guess.
  c -= (c - centre0).dot(a) * a;
  AxisFit fit;
  fit.axis = a;
  fit.centre = c;
  r = residuals(a, c);
  for (int i = 0; i < n; ++i) {
    fit.proximal_deviation.push_back(r.segment<3>(3 * (i * np)).norm());
    fit.distal_deviation.push_back(np > 1 ? r.segment<3>(3 * (i * np + 1)).norm() : 0.0);
    double further = 0.0;
    for (int k = 2; k < np; ++k) further = std::max(further, r.segment<3>(3 * (i * np + k)).norm());
    fit.further_deviation.push_back(further);
  }
  return fit;
}

double MaxOf(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }
double RmsOf(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return v.empty() ? 0.0 : std::sqrt(s / v.size());
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The exact chain.

struct OsimChainKinematics::Data {
  std::string file;
  std::string sha256;  // of the file's bytes as read
  OsimFunctionReading reading = OsimFunctionReading::kOpenSim;
  Rigid3d pelvis_from_opensim_pelvis;
  struct Axis {
    bool rotation = true;
    Vector3d axis = Vector3d::UnitZ();
    int joint = -1;       // our joint driving it, -1: constant (its coordinate held) or extra
    int extra = -1;       // the extra coordinate driving it (OsimReadOptions::extra_coordinates), -1: none
    double sign = 1.0;    // coordinate = sign x our angle
    double constant = 0;  // value when joint < 0
    Function function;
  };
  struct Body {
    std::string name;
    int parent = -1;                // index into bodies (the segment order); -1 for the pelvis
    Rigid3d parent_offset;          // parent body from the joint's parent frame
    Rigid3d child_offset_inverse;   // the joint's child frame from this body
    std::vector<Axis> axes;
    std::vector<int> own_joints;    // our joints on this body's joint
    std::vector<int> chain_joints;  // our joints from the pelvis down to this body
    std::vector<int> own_extra;     // extra coordinates on this body's joint
    std::vector<int> chain_extra;   // extra coordinates from the pelvis down to this body
  };
  // The segments' bodies (LegModel segment order), then the free welded bodies (parent: a segment or
  // a free welded body before it).
  std::vector<Body> bodies;
  std::vector<std::string> extra_names;
  std::vector<JointLimit> extra_limits;
  // The root joint (ground to pelvis) and the coordinate names of its axes, for poses given as
  // OpenSim coordinates; has_root_joint false when the pelvis has no readable joint to ground.
  bool has_root_joint = false;
  Rigid3d root_parent_offset, root_child_offset_inverse;
  std::vector<std::pair<std::string, Axis>> root_axes;
  // Our joint -> its OpenSim coordinate and sign.
  std::array<std::string, kNumJoints> coordinate_of_joint;
  std::array<double, kNumJoints> sign_of_joint{};
  struct MarkerOnBody {
    int body = 0;
    Vector3d location = Vector3d::Zero();  // in the body (welded bodies' markers carried over)
  };
  std::vector<MarkerOnBody> markers;
};

OsimChainKinematics::OsimChainKinematics(std::shared_ptr<const Data> data)
    : data_(std::move(data)), world_from_body_(data_->bodies.size()), extra_twist_(data_->extra_names.size()) {}

std::unique_ptr<MarkerKinematics> OsimChainKinematics::Clone() const {
  return std::make_unique<OsimChainKinematics>(data_);
}

int OsimChainKinematics::num_markers() const { return static_cast<int>(data_->markers.size()); }

const std::string& OsimChainKinematics::file() const { return data_->file; }

const std::string& OsimChainKinematics::sha256() const { return data_->sha256; }

OsimFunctionReading OsimChainKinematics::function_reading() const { return data_->reading; }

std::string OsimChainKinematics::Describe() const {
  return "exact OpenSim chain of " + data_->file +
         (data_->reading == OsimFunctionReading::kNimble ? " (Nimble's function reading)" : "");
}

int OsimChainKinematics::num_extra_coordinates() const { return static_cast<int>(data_->extra_names.size()); }
const std::vector<std::string>& OsimChainKinematics::extra_coordinate_names() const { return data_->extra_names; }
std::vector<JointLimit> OsimChainKinematics::extra_coordinate_limits() const { return data_->extra_limits; }
bool OsimChainKinematics::MarkerMovesWithExtra(int marker) const {
  return !data_->bodies[data_->markers.at(marker).body].chain_extra.empty();
}

void OsimChainKinematics::Update(const PoseParameters& q, std::span<const double> extra, std::span<const int> only_bodies) {
  LEGTRACK_CHECK(extra.empty() || extra.size() == data_->extra_names.size())
      << extra.size() << " extra coordinates for " << data_->extra_names.size();
  if (posed_ && q == posed_q_) {
    bool same = std::equal(extra.begin(), extra.end(), posed_extra_.begin(), posed_extra_.end());
    if (!same && !only_bodies.empty()) {
      same = std::all_of(only_bodies.begin(), only_bodies.end(), [&](int b) { return data_->bodies.at(b).chain_extra.empty(); });
    }
    if (same) return;
  }
  posed_ = true;
  posed_q_ = q;
  posed_extra_.assign(extra.begin(), extra.end());
  const Vector3d r = q.segment<3>(3);
  root_translation_ = q.head<3>();
  root_left_jacobian_ = LeftJacobianSO3(r);
  world_from_body_[0] = Rigid3d(ExpSO3(r), root_translation_) * data_->pelvis_from_opensim_pelvis;
  for (size_t b = 1; b < data_->bodies.size(); ++b) {
    const Data::Body& body = data_->bodies[b];
    const Rigid3d world_from_pf = world_from_body_[body.parent] * body.parent_offset;
    Matrix3d R = Matrix3d::Identity();
    Vector3d t = Vector3d::Zero();
    // Per own joint: angular velocity and translation rate in the parent frame, per unit angle.
    const int num_own = static_cast<int>(body.own_joints.size());
    // Own extra coordinates after the own joints (a body has one or the other in practice).
    constexpr int kMaxOwn = 6;
    const int num_extra = static_cast<int>(body.own_extra.size());
    LEGTRACK_CHECK(num_own + num_extra <= kMaxOwn);
    Vector3d omega[kMaxOwn], dt[kMaxOwn];
    for (int i = 0; i < num_own + num_extra; ++i) omega[i] = dt[i] = Vector3d::Zero();
    for (const Data::Axis& a : body.axes) {
      double value = a.constant, rate = 0.0;
      int own = -1;
      if (a.joint >= 0) {
        const double c = a.sign * q[kNumRootParameters + a.joint];
        value = a.function.Value(c);
        rate = a.sign * a.function.Derivative(c);
        for (int i = 0; i < num_own; ++i) {
          if (body.own_joints[i] == a.joint) own = i;
        }
      } else if (a.extra >= 0) {
        const double c = extra.empty() ? 0.0 : extra[a.extra];
        value = a.function.Value(c);
        rate = a.function.Derivative(c);
        for (int i = 0; i < num_extra; ++i) {
          if (body.own_extra[i] == a.extra) own = num_own + i;
        }
      }
      if (a.rotation) {
        if (own >= 0) omega[own] += rate * (R * a.axis);
        R = R * AxisAngle(a.axis, value);
      } else {
        t += value * a.axis;
        if (own >= 0) dt[own] += rate * a.axis;
      }
    }
    const Rigid3d world_from_cf = world_from_pf * Rigid3d(R, t);
    world_from_body_[b] = world_from_cf * body.child_offset_inverse;
    for (int i = 0; i < num_own + num_extra; ++i) {
      const Vector3d w = world_from_pf.rotation * omega[i];
      Vector6d& xi = i < num_own ? joint_twist_[body.own_joints[i]] : extra_twist_[body.own_extra[i - num_own]];
      xi.head<3>() = w;
      xi.tail<3>() = world_from_pf.rotation * dt[i] - w.cross(world_from_cf.translation);
    }
  }
}

void OsimChainKinematics::LinearizePoint(int body, const Vector3d& location, Vector3d* point, PointPoseJacobian* J,
                                         double* J_extra) const {
  const Vector3d p = world_from_body_[body] * location;
  *point = p;
  if (J_extra != nullptr) {
    const int n = num_extra_coordinates();
    Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> Je(J_extra, 3, n);
    Je.setZero();
    for (int k : data_->bodies[body].chain_extra) {
      const Vector6d& xi = extra_twist_[k];
      Je.col(k) = xi.head<3>().cross(p) + xi.tail<3>();
    }
  }
  if (J == nullptr) return;
  J->setZero();
  J->block<3, 3>(0, 0).setIdentity();
  J->block<3, 3>(0, 3) = -Hat(p - root_translation_) * root_left_jacobian_;
  for (int j : data_->bodies[body].chain_joints) {
    const Vector6d& xi = joint_twist_[j];
    J->col(kNumRootParameters + j) = xi.head<3>().cross(p) + xi.tail<3>();
  }
}

void OsimChainKinematics::LinearizeMarkers(const PoseParameters& q, std::span<const int> marker_ids,
                                           std::span<Eigen::Vector3d> points_in_world,
                                           std::span<PointPoseJacobian> J_point_pose) {
  Update(q);
  LEGTRACK_CHECK(points_in_world.empty() || points_in_world.size() == marker_ids.size());
  LEGTRACK_CHECK(J_point_pose.empty() || J_point_pose.size() == marker_ids.size());
  for (size_t i = 0; i < marker_ids.size(); ++i) {
    const Data::MarkerOnBody& m = data_->markers[marker_ids[i]];
    Vector3d p;
    LinearizePoint(m.body, m.location, &p, J_point_pose.empty() ? nullptr : &J_point_pose[i]);
    if (!points_in_world.empty()) points_in_world[i] = p;
  }
}

void OsimChainKinematics::LinearizeMarkersWithExtra(const PoseParameters& q, std::span<const double> extra,
                                                    std::span<const int> marker_ids, std::span<Eigen::Vector3d> points_in_world,
                                                    std::span<PointPoseJacobian> J_point_pose, std::span<double> J_point_extra) {
  const int n = num_extra_coordinates();
  LEGTRACK_CHECK(static_cast<int>(extra.size()) == n) << extra.size() << " extra coordinates for " << n;
  Update(q, extra);
  LEGTRACK_CHECK(points_in_world.empty() || points_in_world.size() == marker_ids.size());
  LEGTRACK_CHECK(J_point_pose.empty() || J_point_pose.size() == marker_ids.size());
  LEGTRACK_CHECK(J_point_extra.empty() || J_point_extra.size() == 3 * n * marker_ids.size());
  for (size_t i = 0; i < marker_ids.size(); ++i) {
    const Data::MarkerOnBody& m = data_->markers[marker_ids[i]];
    Vector3d p;
    LinearizePoint(m.body, m.location, &p, J_point_pose.empty() ? nullptr : &J_point_pose[i],
                   J_point_extra.empty() ? nullptr : J_point_extra.data() + 3 * n * i);
    if (!points_in_world.empty()) points_in_world[i] = p;
  }
}

std::vector<double> OsimChainKinematics::ExtraFromOpenSimCoordinates(const std::map<std::string, double>& coordinates) const {
  std::vector<double> out;
  for (const std::string& name : data_->extra_names) {
    const auto it = coordinates.find(name);
    out.push_back(it == coordinates.end() ? 0.0 : it->second);
  }
  return out;
}

void OsimChainKinematics::LinearizeJointCentres(const PoseParameters& q, std::span<const int> segments,
                                                std::span<Eigen::Vector3d> centres_in_world,
                                                std::span<PointPoseJacobian> J_point_pose) {
  Update(q, {}, segments);
  LEGTRACK_CHECK(centres_in_world.empty() || centres_in_world.size() == segments.size());
  LEGTRACK_CHECK(J_point_pose.empty() || J_point_pose.size() == segments.size());
  for (size_t i = 0; i < segments.size(); ++i) {
    LEGTRACK_CHECK(segments[i] > 0 && segments[i] < static_cast<int>(data_->bodies.size())) << "segment " << segments[i];
    // The child frame origin in the body: child_offset_inverse maps body coordinates to the child frame.
    const Vector3d location = data_->bodies[segments[i]].child_offset_inverse.Inverse().translation;
    Vector3d p;
    LinearizePoint(segments[i], location, &p, J_point_pose.empty() ? nullptr : &J_point_pose[i]);
    if (!centres_in_world.empty()) centres_in_world[i] = p;
  }
}

Rigid3d OsimChainKinematics::WorldFromBody(const PoseParameters& q, int segment) {
  Update(q);
  return world_from_body_.at(segment);
}

LegPose OsimChainKinematics::PoseFromOpenSimCoordinates(const std::map<std::string, double>& coordinates) const {
  auto value = [&](const std::string& name) {
    const auto it = coordinates.find(name);
    return it == coordinates.end() ? 0.0 : it->second;
  };
  LegPose pose;
  for (int j = 0; j < kNumJoints; ++j) pose.angles[j] = data_->sign_of_joint[j] * value(data_->coordinate_of_joint[j]);
  if (!data_->has_root_joint) ThrowInputError(data_->file, "the pelvis has no joint to ground to pose it by coordinates");
  Matrix3d R = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();
  for (const auto& [name, a] : data_->root_axes) {
    const double v = name.empty() ? a.constant : a.function.Value(value(name));
    if (a.rotation) {
      R = R * AxisAngle(a.axis, v);
    } else {
      t += v * a.axis;
    }
  }
  const Rigid3d ground_from_osim_pelvis = data_->root_parent_offset * Rigid3d(R, t) * data_->root_child_offset_inverse;
  const Rigid3d world_from_ground(OursFromOpenSim(), Vector3d::Zero());
  pose.world_from_pelvis = world_from_ground * ground_from_osim_pelvis * data_->pelvis_from_opensim_pelvis.Inverse();
  return pose;
}

std::vector<Eigen::Vector3d> OsimChainKinematics::MarkersInWorld(const LegPose& pose, std::span<const double> extra) {
  std::vector<int> ids(data_->markers.size());
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  std::vector<Vector3d> points(ids.size());
  const std::vector<double> zeros(extra.empty() ? data_->extra_names.size() : 0, 0.0);
  LinearizeMarkersWithExtra(pose.ToParameters(), extra.empty() ? std::span<const double>(zeros) : extra, ids, points, {}, {});
  return points;
}

// ---------------------------------------------------------------------------------------------
// OsimSpline.

OsimSpline::OsimSpline(std::vector<double> x, std::vector<double> y, const std::string& where)
    : x_(std::move(x)), y_(std::move(y)) {
  const size_t n = x_.size();
  if (n != y_.size()) {
    ThrowInputError(where, "spline x and y differ in length (" + std::to_string(n) + " and " +
                               std::to_string(y_.size()) + ")");
  }
  if (n < 2) ThrowInputError(where, "a spline needs at least 2 points");
  for (size_t i = 0; i + 1 < n; ++i) {
    if (!(x_[i + 1] > x_[i])) ThrowInputError(where, "spline x values must increase (x[" + std::to_string(i + 1) + "])");
  }
  b_.assign(n, 0.0);
  c_.assign(n, 0.0);
  d_.assign(n, 0.0);
  std::vector<double> h(n - 1), slope(n - 1);
  for (size_t i = 0; i + 1 < n; ++i) {
    h[i] = x_[i + 1] - x_[i];
    slope[i] = (y_[i + 1] - y_[i]) / h[i];
  }
  if (n == 2) {
    b_[0] = b_[1] = slope[0];
    return;
  }
  // Unknowns s_i = y''(x_i) / 6. Interior rows: continuity of the first derivative. End rows: the
  // third derivative (s_1 - s_0) / h_0 equals that of the cubic through the first four points (6 x
  // its third divided difference / 6), likewise at the far end; with 3 points, s_0 = s_1 = s_2.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(n);
  for (size_t i = 1; i + 1 < n; ++i) {
    A(i, i - 1) = h[i - 1];
    A(i, i) = 2.0 * (h[i - 1] + h[i]);
    A(i, i + 1) = h[i];
    rhs[i] = slope[i] - slope[i - 1];
  }
  A(0, 0) = -h[0];
  A(0, 1) = h[0];
  A(n - 1, n - 2) = h[n - 2];
  A(n - 1, n - 1) = -h[n - 2];
  if (n > 3) {
    // Third divided differences of the end quadruples, times h^2.
    auto third = [&](size_t i) {  // points i..i+3
      const double d2a = (slope[i + 1] - slope[i]) / (x_[i + 2] - x_[i]);
      const double d2b = (slope[i + 2] - slope[i + 1]) / (x_[i + 3] - x_[i + 1]);
      return (d2b - d2a) / (x_[i + 3] - x_[i]);
    };
    rhs[0] = h[0] * h[0] * third(0);
    rhs[n - 1] = -h[n - 2] * h[n - 2] * third(n - 4);
  }
  const Eigen::VectorXd s = A.partialPivLu().solve(rhs);
  for (size_t i = 0; i + 1 < n; ++i) {
    b_[i] = slope[i] - h[i] * (s[i + 1] + 2.0 * s[i]);
    c_[i] = 3.0 * s[i];
    d_[i] = (s[i + 1] - s[i]) / h[i];
  }
  b_[n - 1] = slope[n - 2] + h[n - 2] * (s[n - 2] + 2.0 * s[n - 1]);
  c_[n - 1] = 3.0 * s[n - 1];
  d_[n - 1] = d_[n - 2];
}

double OsimSpline::Value(double x) const {
  const size_t n = x_.size();
  if (n == 0) return 0.0;
  if (x <= x_[0]) return y_[0] + (x - x_[0]) * b_[0];
  if (x >= x_[n - 1]) return y_[n - 1] + (x - x_[n - 1]) * b_[n - 1];
  const size_t k = static_cast<size_t>(std::upper_bound(x_.begin(), x_.end(), x) - x_.begin()) - 1;
  const double dx = x - x_[k];
  return y_[k] + dx * (b_[k] + dx * (c_[k] + dx * d_[k]));
}

double OsimSpline::Derivative(double x) const {
  const size_t n = x_.size();
  if (n == 0) return 0.0;
  if (x <= x_[0]) return b_[0];
  if (x >= x_[n - 1]) return b_[n - 1];
  const size_t k = static_cast<size_t>(std::upper_bound(x_.begin(), x_.end(), x) - x_.begin()) - 1;
  const double dx = x - x_[k];
  return b_[k] + dx * (2.0 * c_[k] + 3.0 * dx * d_[k]);
}

// ---------------------------------------------------------------------------------------------
// Tables and options.

std::vector<OsimJointMapping> DefaultOsimJointMappings() {
  std::vector<OsimJointMapping> table;
  for (auto name : kJointNames) {
    OsimJointMapping m;
    m.joint = std::string(name);
    m.coordinate = std::string(name);
    if (m.joint.rfind("knee_angle", 0) == 0) {
      m.fit_lower = 0.0;
      m.fit_upper = 70.0 * kDeg;
    }
    table.push_back(m);
  }
  return table;
}

std::vector<OsimSegmentMapping> DefaultOsimSegmentMappings() {
  std::vector<OsimSegmentMapping> table = {{"pelvis", "", "pelvis", {}}};
  for (const char* s : {"_r", "_l"}) {
    const std::string side = s;
    table.push_back({"thigh" + side, "pelvis", "femur" + side, {}});
    table.push_back({"shank" + side, "thigh" + side, "tibia" + side, {}});
    table.push_back({"talus" + side, "shank" + side, "talus" + side, {}});
    table.push_back({"foot" + side, "talus" + side, "calcn" + side, {"toes" + side}});
  }
  return table;
}

OsimReadOptions WithFreeLumbar(OsimReadOptions options) {
  for (OsimSegmentMapping& s : options.segments) {
    if (s.parent.empty() && std::find(s.welded_bodies.begin(), s.welded_bodies.end(), "torso") == s.welded_bodies.end()) {
      s.welded_bodies.push_back("torso");
    }
  }
  for (const char* c : kLumbarCoordinateNames) {
    if (std::find(options.extra_coordinates.begin(), options.extra_coordinates.end(), c) == options.extra_coordinates.end()) {
      options.extra_coordinates.push_back(c);
    }
  }
  return options;
}

bool HasFreeableLumbar(const OsimReadSummary& summary) {
  const auto has = [](const std::vector<std::string>& names, const std::string& name) {
    return std::find(names.begin(), names.end(), name) != names.end();
  };
  if (!has(summary.bodies_dropped, "torso")) return false;
  for (const char* c : kLumbarCoordinateNames) {
    if (!has(summary.ignored_coordinates, c)) return false;
  }
  return true;
}

std::vector<std::string> TorsoMarkers(const OsimReadSummary& summary) {
  std::vector<std::string> names;
  for (const auto& [marker, body] : summary.markers_dropped) {
    if (body == "torso") names.push_back(marker);
  }
  return names;
}

OsimReadOptions WithFreeArms(OsimReadOptions options) {
  options = WithFreeLumbar(std::move(options));
  for (OsimSegmentMapping& s : options.segments) {
    if (!s.parent.empty()) continue;
    for (const char* side : {"_r", "_l"}) {
      for (const char* body : {"humerus", "ulna", "radius"}) {
        const std::string name = std::string(body) + side;
        if (std::find(s.welded_bodies.begin(), s.welded_bodies.end(), name) == s.welded_bodies.end()) s.welded_bodies.push_back(name);
      }
    }
  }
  for (const char* side : {"_r", "_l"}) {
    for (const char* c : {"arm_flex", "arm_add", "arm_rot", "elbow_flex", "pro_sup"}) {
      const std::string name = std::string(c) + side;
      if (std::find(options.extra_coordinates.begin(), options.extra_coordinates.end(), name) == options.extra_coordinates.end()) {
        options.extra_coordinates.push_back(name);
      }
    }
  }
  return options;
}

namespace {
constexpr EnumName<OsimFunctionReading> kOsimFunctionReadingNames[] = {
    {OsimFunctionReading::kOpenSim, "opensim", "PolynomialFunction highest power first"},
    {OsimFunctionReading::kNimble, "nimble", "lowest power first, as AddBiomechanics"}};
}  // namespace

std::string OsimFunctionReadingToString(OsimFunctionReading reading) {
  return EnumToName(kOsimFunctionReadingNames, reading);
}

OsimFunctionReading StringToOsimFunctionReading(const std::string& name, const std::string& where) {
  return EnumFromName(kOsimFunctionReadingNames, name, where, "function reading");
}

void OsimReadOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    ThrowInputError("osim." + field + " = " + value, rule);
  };
  if (joints.size() != static_cast<size_t>(kNumJoints)) {
    fail("joints", CountOf(joints.size(), "entry", "entries"), "expected " + std::to_string(kNumJoints) + " entries");
  }
  std::set<std::string> seen;
  for (const auto& j : joints) {
    if (JointIndexFromName(j.joint) < 0) fail("joints[].joint", "'" + j.joint + "'", "unknown joint");
    if (!seen.insert(j.joint).second) fail("joints[].joint", "'" + j.joint + "'", "listed twice");
    const std::string field = "joints['" + j.joint + "']";
    if (j.coordinate.empty()) fail(field + ".coordinate", "''", "must name a coordinate");
    if (j.sign < -1 || j.sign > 1) fail(field + ".sign", std::to_string(j.sign), "must be -1, 0 or +1");
    if (!std::isfinite(j.fit_lower)) fail(field + ".fit_lower", FormatDouble(j.fit_lower), "must be finite");
    if (!std::isfinite(j.fit_upper)) fail(field + ".fit_upper", FormatDouble(j.fit_upper), "must be finite");
  }
  if (segments.empty()) fail("segments", "[]", "must list the root segment first");
  if (!segments[0].parent.empty()) {
    fail("segments['" + segments[0].segment + "'].parent", "'" + segments[0].parent + "'",
         "the first segment must be the root (no parent)");
  }
  std::set<std::string> names;
  for (const auto& s : segments) {
    if (s.segment.empty()) fail("segments[].segment", "''", "must name a segment");
    if (s.body.empty()) fail("segments['" + s.segment + "'].body", "''", "must name a body");
    if (!s.parent.empty() && !names.count(s.parent)) {
      fail("segments['" + s.segment + "'].parent", "'" + s.parent + "'", "is not listed before it");
    }
    if (!names.insert(s.segment).second) fail("segments[].segment", "'" + s.segment + "'", "listed twice");
  }
  if (!(fit_step > 0.0 && fit_step <= 5.0 * kDeg)) fail("fit_step", FormatDouble(fit_step), "must be in (0, 5 deg]");
}

std::string OsimReadSummary::BriefReport() const {
  std::ostringstream out;
  out << "OpenSim model " << model_name << " (" << file << ", version " << document_version << ")\n";
  out << "  bodies read: " << bodies_read.size() << ", dropped: " << bodies_dropped.size() << "\n";
  out << "  markers kept: " << markers_kept.size() << ", dropped: " << markers_dropped.size();
  if (!markers_dropped.empty()) {
    out << " (";
    for (size_t i = 0; i < markers_dropped.size(); ++i) {
      out << (i ? ", " : "") << markers_dropped[i].first << " on " << markers_dropped[i].second;
    }
    out << ")";
  }
  out << "\n";
  for (const auto& j : joints) {
    out << "  " << j.joint << " = " << (j.sign > 0 ? "+" : "-") << j.coordinate << " (" << j.osim_joint
        << (j.exact ? ", exact" : ", fixed-axis approximation");
    if (j.locked && j.limit.lower == j.limit.upper) {
      char value[32];
      std::snprintf(value, sizeof(value), "%.2f", j.limit.lower / kDeg);
      out << ", locked in the file: held at " << value << " deg";
    } else if (j.locked) {
      out << ", locked in the file, free here";
    }
    out << ")\n";
  }
  for (const auto& a : approximations) {
    char line[256];
    std::snprintf(line, sizeof(line),
                  "  %s approximated by a fixed axis over %.0f-%.0f deg: max deviation %.2f mm at the knee, %.2f mm "
                  "at the ankle, %.2f mm at the foot (rms %.2f / %.2f mm), axis tilt %.2f deg\n",
                  a.joint.c_str(), a.fit_lower / kDeg, a.fit_upper / kDeg, 1e3 * a.max_proximal_deviation,
                  1e3 * a.max_distal_deviation, 1e3 * a.max_further_deviation, 1e3 * a.rms_proximal_deviation,
                  1e3 * a.rms_distal_deviation, a.axis_tilt / kDeg);
    out << line;
  }
  for (const auto& n : notes) out << "  note: " << n << "\n";
  return out.str();
}

// ---------------------------------------------------------------------------------------------
// The reader.

namespace {

// A welded body whose joint has an extra coordinate (OsimReadOptions::extra_coordinates), or hangs
// from such a body: free in the exact chain.
struct FreeWelded {
  std::string body;
  int segment = 0;
  int parent_free = -1;  // index into free_welded of its parent, -1: fixed to the segment
};

// Joint centres and foot points of one side at the zero pose (our pelvis frame): the surface's measures.
struct SurfaceSide {
  Vector3d hip, knee, ankle, heel, toes;
};

// What BuildOsim's steps share: the model as read, the options, and what the steps build from them.
struct OsimBuild {
  OsimBuild(const Document& doc, const OsimReadOptions& read_options)
      : options(read_options), m(ReadModel(doc)), file(doc.file()), A(OursFromOpenSim()),
        num_segments(static_cast<int>(read_options.segments.size())), segs(num_segments), reports(kNumJoints) {}

  // Index of our segment `name` in OsimReadOptions::segments, -1 if absent.
  int SegmentIndex(const std::string& name) const {
    for (int k = 0; k < num_segments; ++k) {
      if (options.segments[k].segment == name) return k;
    }
    return -1;
  }
  // The read joint that has `body` as its child (InputError if none, or of a type not read).
  const Joint& JointTo(const std::string& body) const {
    const auto it = m.joints_by_child.find(body);
    if (it == m.joints_by_child.end()) ThrowInputError(file, "body '" + body + "' has no joint to a parent");
    if (!it->second.read) {
      ThrowInputError(it->second.where, "joint '" + it->second.name + "' of type " + it->second.type + " is not read",
                      "Supported joint types: CustomJoint, PinJoint, WeldJoint");
    }
    return it->second;
  }

  const OsimReadOptions& options;
  OsimModel m;
  std::string file;
  Matrix3d A;  // ours from OpenSim's axes
  int num_segments = 0;
  OsimReadSummary summary;
  std::vector<SegmentBuild> segs;
  std::map<std::string, int> segment_of_body;        // body (main or welded) -> segment
  std::vector<FreeWelded> free_welded;
  std::map<std::string, int> mapping_of_coordinate;  // coordinate -> index into options.joints
  LegModelDefinition def;
  std::vector<OsimJointReport> reports;              // per joint of ours
  std::set<std::string> used_coordinates;            // the mapped coordinates met on our segments' joints
  std::vector<OsimChainKinematics::Data::MarkerOnBody> chain_markers;
  SurfaceSide sides[2];
};

// Nimble's function reading: PolynomialFunction coefficients taken lowest power first, noted.
void ApplyNimbleReading(OsimBuild& b) {
  std::string changed;
  for (auto& [child, joint] : b.m.joints_by_child) {
    int n = 0;
    for (TransformAxis& a : joint.axes) n += ToNimbleReading(&a.function);
    if (n > 0) changed += (changed.empty() ? "" : ", ") + joint.name + " (" + std::to_string(n) + ")";
  }
  b.summary.notes.push_back("Nimble's function reading: PolynomialFunction coefficients taken lowest power first" +
                            (changed.empty() ? std::string(" (no polynomial in the file)") : " on " + changed));
}

// The segments and their main bodies.
void ReadSegmentBodies(OsimBuild& b) {
  for (int k = 0; k < b.num_segments; ++k) {
    const OsimSegmentMapping& sm = b.options.segments[k];
    if (!b.m.HasBody(sm.body)) {
      ThrowInputError(b.file, "missing body '" + sm.body + "' (for segment " + sm.segment + ")",
                      "Give the body names in OsimReadOptions::segments");
    }
    b.segs[k].name = sm.segment;
    b.segs[k].body = sm.body;
    b.segs[k].parent = b.SegmentIndex(sm.parent);
    b.segment_of_body[sm.body] = k;
    b.summary.bodies_read.push_back(sm.body);
  }
}

// Welded body `w` of segment k (on the segment's body or on a body welded to it before):
// body_from_welded at zero coordinates; free in the exact chain when its joint has an extra
// coordinate or it hangs from a free one. Records the extra coordinates found.
void WeldBody(OsimBuild& b, int k, const std::string& w, std::set<std::string>* extra_found) {
  SegmentBuild& seg = b.segs[k];
  const Joint& j = b.JointTo(w);
  const bool on_segment_body = j.parent_body == seg.body;
  if (!on_segment_body && !seg.body_from_welded.count(j.parent_body)) {
    ThrowInputError(j.where, "body '" + w + "' hangs from '" + j.parent_body + "', expected '" + seg.body +
                                 "' or a body welded to it before");
  }
  seg.body_from_welded[w] =
      (on_segment_body ? Rigid3d() : seg.body_from_welded.at(j.parent_body)) * ParentFromChild(j, {});
  b.segment_of_body[w] = k;
  b.summary.bodies_read.push_back(w);
  int parent_free = -1;
  for (size_t f = 0; f < b.free_welded.size(); ++f) {
    if (b.free_welded[f].body == j.parent_body) parent_free = static_cast<int>(f);
  }
  bool is_free = parent_free >= 0;
  const std::vector<std::string>& extra = b.options.extra_coordinates;
  for (const std::string& c : j.coordinates) {
    if (std::find(extra.begin(), extra.end(), c) != extra.end()) {
      is_free = true;
      extra_found->insert(c);
      b.summary.notes.push_back(w + " welded to " + seg.name + " at " + c + " = 0 in the leg model, " + c +
                                " free in the exact chain (joint " + j.name + ")");
      continue;
    }
    b.summary.coordinates_held.push_back(c);
    b.summary.notes.push_back(w + " welded to " + seg.name + " at " + c + " = 0 (joint " + j.name + ")");
  }
  if (is_free) b.free_welded.push_back({w, k, parent_free});
}

// Every segment's welded bodies; each extra coordinate must be one of theirs; the bodies not kept.
void ReadWeldedBodies(OsimBuild& b) {
  std::set<std::string> extra_found;
  for (int k = 0; k < b.num_segments; ++k) {
    for (const std::string& w : b.options.segments[k].welded_bodies) {
      if (!b.m.HasBody(w)) {
        b.summary.notes.push_back("no body '" + w + "' to weld to " + b.segs[k].name);
        continue;
      }
      WeldBody(b, k, w, &extra_found);
    }
  }
  for (const std::string& c : b.options.extra_coordinates) {
    if (!extra_found.count(c)) {
      ThrowInputError(b.file, "extra coordinate '" + c + "' is not a coordinate of a welded body's joint",
                      "Weld the body it moves to a segment (OsimReadOptions::segments welded_bodies), or leave it out");
    }
  }
  b.summary.extra_coordinates = b.options.extra_coordinates;
  for (const std::string& body : b.m.body_order) {
    if (!b.segment_of_body.count(body)) b.summary.bodies_dropped.push_back(body);
  }
}

// Joint mapping: coordinate -> (our joint).
void MapCoordinates(OsimBuild& b) {
  for (size_t i = 0; i < b.options.joints.size(); ++i) {
    const OsimJointMapping& jm = b.options.joints[i];
    const auto it = b.m.coordinates.find(jm.coordinate);
    if (it == b.m.coordinates.end()) {
      ThrowInputError(b.file, "missing coordinate '" + jm.coordinate + "' (for joint " + jm.joint + ")",
                      "Map our joints to this model's coordinates in OsimReadOptions::joints");
    }
    if (b.mapping_of_coordinate.count(jm.coordinate)) {
      ThrowInputError("osim read options", "coordinate '" + jm.coordinate + "' drives two joints");
    }
    b.mapping_of_coordinate[jm.coordinate] = static_cast<int>(i);
  }
}

// Pelvis: frame origin midway between the centres of the joints of its children.
void PlacePelvisOrigin(OsimBuild& b) {
  const int root = 0;
  Vector3d sum = Vector3d::Zero();
  int count = 0;
  for (int k = 1; k < b.num_segments; ++k) {
    if (b.segs[k].parent != root) continue;
    const Joint& j = b.JointTo(b.segs[k].body);
    sum += (j.parent_offset * JointMotion(j, {})).translation;
    ++count;
  }
  b.segs[root].origin_in_body = count > 0 ? Vector3d(sum / count) : Vector3d::Zero();
  b.summary.pelvis_from_opensim_pelvis = Rigid3d(b.A, -(b.A * b.segs[root].origin_in_body));
}

// A segment's joint at zero coordinates, in OpenSim axes.
struct JointFrame {
  Matrix3d r0;                                         // S_p from S_k at zero
  Vector3d origin;                                     // joint centre in S_p
  Vector3d origin_in_body;                             // S_k's origin in its body
  std::vector<std::pair<std::string, Vector3d>> axes;  // coordinate, axis in S_k (sign +1)
  std::optional<OsimAxisApproximation> approximation;
};

// Our joints on OpenSim joint j, in the order of its transform axes; its other coordinates are held.
std::vector<std::string> MappedCoordinates(OsimBuild& b, const Joint& j) {
  std::vector<std::string> mapped;
  for (const TransformAxis& a : j.axes) {
    if (!a.coordinate.empty() && b.mapping_of_coordinate.count(a.coordinate) &&
        std::find(mapped.begin(), mapped.end(), a.coordinate) == mapped.end()) {
      mapped.push_back(a.coordinate);
    }
  }
  for (const std::string& c : j.coordinates) {
    if (!b.mapping_of_coordinate.count(c)) b.summary.coordinates_held.push_back(c);
  }
  if (static_cast<int>(mapped.size()) > LegModel::kMaxJointsPerSegment) {
    ThrowInputError(j.where, "joint '" + j.name + "' has more than 3 of our coordinates");
  }
  return mapped;
}

// Exact: translations constant at their (held) values; rotations constant or of slope +-1 in one
// mapped coordinate, each mapped coordinate in one rotation. Else `why` says what is not.
bool IsExactJoint(const OsimBuild& b, const Joint& j, std::string* why) {
  bool exact = true;
  std::map<std::string, int> uses;
  for (const TransformAxis& a : j.axes) {
    const bool driven = !a.coordinate.empty() && b.mapping_of_coordinate.count(a.coordinate);
    if (!driven) continue;
    double slope = 0, intercept = 0;
    if (!a.rotation) {
      exact = false;
      *why = "a translation depends on " + a.coordinate;
    } else if (!a.function.Affine(&slope, &intercept) || std::abs(std::abs(slope) - 1.0) > 1e-12) {
      exact = false;
      *why = "a rotation is a nonlinear function of " + a.coordinate;
    } else if (++uses[a.coordinate] > 1) {
      exact = false;
      *why = a.coordinate + " drives two rotations";
    }
  }
  return exact;
}

// An exact joint's frame: R(q) = K1 J1 K2 J2 K3 J3 = (K1 K2 K3) J1' J2' J3', J_i' about
// (K_i+1 .. K_3)^T a_i.
JointFrame ExactJointFrame(const OsimBuild& b, const Joint& j, const Rigid3d& parent_from_body) {
  JointFrame frame;
  Matrix3d k_right = Matrix3d::Identity();
  std::vector<std::pair<std::string, Vector3d>> reversed;
  Vector3d t0 = Vector3d::Zero();
  for (int i = static_cast<int>(j.axes.size()) - 1; i >= 0; --i) {
    const TransformAxis& a = j.axes[i];
    const bool driven = !a.coordinate.empty() && b.mapping_of_coordinate.count(a.coordinate);
    if (!a.rotation) {
      t0 += a.function.Value(0.0) * a.axis;  // driven translations make the joint inexact
      continue;
    }
    double slope = 0, intercept = a.function.Value(0.0);
    if (driven) a.function.Affine(&slope, &intercept);
    if (driven) reversed.emplace_back(a.coordinate, Vector3d(k_right.transpose() * (slope * a.axis)));
    k_right = AxisAngle(a.axis, intercept) * k_right;
  }
  frame.axes.assign(reversed.rbegin(), reversed.rend());
  const Matrix3d rco = j.child_offset.rotation;
  for (auto& ja : frame.axes) ja.second = rco * ja.second;
  frame.r0 = j.parent_offset.rotation * k_right * rco.transpose();
  frame.origin = parent_from_body * (j.parent_offset * t0);
  frame.origin_in_body = j.child_offset.translation;
  return frame;
}

// Points on segment k's body for the fixed-axis fit: its joint frame origin and the centre of the
// joint to its child segment, then the points further down the chain at their zero pose (the joint
// centres and welded body origins of the first child, its first child, ...: the subtalar centre and
// the toes), so that the fit weighs the tibia's rotation about its long axis as the foot sees it.
std::vector<Vector3d> PointsDownTheChain(const OsimBuild& b, int k, const Joint& j) {
  std::vector<Vector3d> points = {j.child_offset.translation};
  Rigid3d body_from_descendant;
  for (int parent = k, c = k + 1; c < b.num_segments; ++c) {
    if (b.segs[c].parent != parent) continue;
    const Joint& jc = b.JointTo(b.segs[c].body);
    points.push_back(body_from_descendant * (jc.parent_offset * JointMotion(jc, {})).translation);
    body_from_descendant = body_from_descendant * ParentFromChild(jc, {});
    for (const auto& [w, x] : b.segs[c].body_from_welded) points.push_back(body_from_descendant * x.translation);
    parent = c;
  }
  return points;
}

// The fit range of a fixed-axis joint in OpenSim's coordinate: the mapping's, clipped to the
// coordinate's range (which keeps 0).
void ClipFitRange(const Coordinate& coord, int sign, double* lo, double* hi) {
  if (coord.upper > coord.lower) {
    const double clo = sign > 0 ? coord.lower : -coord.upper, chi = sign > 0 ? coord.upper : -coord.lower;
    *lo = std::max(*lo, std::min(clo, 0.0));
    *hi = std::min(*hi, std::max(chi, 0.0));
  }
}

// A one-coordinate joint that is not exact (segment k, joint j, its coordinate mapped[0]): the
// least-squares fixed axis over the fit range, and how far it deviates.
JointFrame FixedAxisJointFrame(const OsimBuild& b, int k, const Joint& j, const std::vector<std::string>& mapped,
                               const std::string& why, const Rigid3d& parent_from_body) {
  if (mapped.size() != 1) {
    ThrowInputError(j.where, "joint '" + j.name + "' is not a revolute joint about a fixed axis (" + why + ") and has " +
                                 std::to_string(mapped.size()) + " of our coordinates",
                    "Only one-coordinate joints are approximated by a fixed axis");
  }
  const OsimJointMapping& jm = b.options.joints[b.mapping_of_coordinate.at(mapped[0])];
  if (!(jm.fit_lower < jm.fit_upper)) {
    ThrowInputError(j.where, "joint '" + j.name + "' is not a revolute joint about a fixed axis (" + why + ")",
                    "Give a fit range for " + jm.joint + " in OsimReadOptions::joints to approximate it");
  }
  auto motion = [&](double q) { return parent_from_body * ParentFromChild(j, {{mapped[0], q}}); };
  const Rigid3d x0 = motion(0.0);
  // Instantaneous axis at 0 for the sign.
  constexpr double kDelta = 1e-5;
  const Vector3d omega = LogSO3(motion(kDelta).rotation * motion(-kDelta).rotation.transpose()) / (2 * kDelta);
  if (!(omega.norm() > 1e-3)) ThrowInputError(j.where, "joint '" + j.name + "' does not rotate with " + mapped[0]);
  int sign = jm.sign;
  const Vector3d expected = AnatomicalDirection(jm.joint);
  const Vector3d omega_pelvis = b.segs[b.segs[k].parent].pelvis_from_segment_rotation * (b.A * omega.normalized());
  if (sign == 0) sign = omega_pelvis.dot(expected) >= 0 ? 1 : -1;
  double lo = jm.fit_lower, hi = jm.fit_upper;
  ClipFitRange(b.m.coordinates.at(mapped[0]), sign, &lo, &hi);
  std::vector<double> q_samples;
  std::vector<Rigid3d> targets;
  q_samples.push_back(0.0);
  targets.push_back(x0);
  const int steps = std::max(1, static_cast<int>(std::ceil((hi - lo) / b.options.fit_step)));
  for (int i = 0; i <= steps; ++i) {
    const double theta = lo + (hi - lo) * i / steps;
    if (theta == 0.0) continue;
    q_samples.push_back(sign * theta);
    targets.push_back(motion(sign * theta));
  }
  const std::vector<Vector3d> points = PointsDownTheChain(b, k, j);
  const Vector3d centre0 = (parent_from_body * j.parent_offset * JointMotion(j, {})).translation;
  const AxisFit fit = FitFixedAxis(q_samples, targets, points, omega.normalized(), centre0);
  JointFrame frame;
  frame.r0 = x0.rotation;
  frame.origin = fit.centre;
  frame.origin_in_body = x0.Inverse() * fit.centre;
  frame.axes = {{mapped[0], Vector3d(frame.r0.transpose() * fit.axis)}};
  OsimAxisApproximation ap;
  ap.joint = jm.joint;
  ap.osim_joint = j.name;
  ap.fit_lower = lo;
  ap.fit_upper = hi;
  ap.samples = static_cast<int>(q_samples.size());
  ap.max_proximal_deviation = MaxOf(fit.proximal_deviation);
  ap.rms_proximal_deviation = RmsOf(fit.proximal_deviation);
  ap.max_distal_deviation = MaxOf(fit.distal_deviation);
  ap.rms_distal_deviation = RmsOf(fit.distal_deviation);
  ap.max_further_deviation = MaxOf(fit.further_deviation);
  ap.axis_tilt = std::acos(std::clamp(fit.axis.dot(omega.normalized()), -1.0, 1.0));
  frame.approximation = ap;
  return frame;
}

// The sign of our joint on `coordinate`: the mapping's, or from the axis against the anatomical
// direction (InputError when over 60 degrees off it).
int JointSign(const OsimJointMapping& jm, const std::string& coordinate, const Joint& j, const Vector3d& in_pelvis) {
  const Vector3d expected = AnatomicalDirection(jm.joint);
  int sign = jm.sign;
  if (sign == 0) {
    const double cosine = in_pelvis.normalized().dot(expected);
    if (std::abs(cosine) < 0.5) {
      std::ostringstream msg;
      msg << "the axis of " << coordinate << " (joint " << j.name << ") points along (" << in_pelvis.transpose()
          << ") in the pelvis frame, more than 60 degrees off the anatomical direction (" << expected.transpose()
          << ") of " << jm.joint;
      ThrowInputError(j.where, msg.str(), "Give its sign in OsimReadOptions::joints");
    }
    sign = cosine > 0 ? 1 : -1;
  }
  return sign;
}

// Our joints of segment k (its frame `frame`, OpenSim joint j) with their signs and limits, and their
// reports.
void AddSegmentJoints(OsimBuild& b, int k, const Joint& j, const JointFrame& frame, bool exact,
                      const std::array<JointLimit, kNumJoints>& literature, SegmentDefinition* seg) {
  const SegmentBuild& s = b.segs[k];
  for (const auto& [coordinate, axis_osim] : frame.axes) {
    const OsimJointMapping& jm = b.options.joints[b.mapping_of_coordinate.at(coordinate)];
    const Coordinate& coord = b.m.coordinates.at(coordinate);
    b.used_coordinates.insert(coordinate);
    const Vector3d axis = b.A * axis_osim;
    const int sign = JointSign(jm, coordinate, j, s.pelvis_from_segment_rotation * axis);
    JointDefinition jd;
    jd.name = jm.joint;
    jd.axis = sign * axis;
    if (b.options.limits_from_file && coord.upper >= coord.lower && (coord.upper > coord.lower || coord.locked)) {
      jd.limit = sign > 0 ? JointLimit{coord.lower, coord.upper} : JointLimit{-coord.upper, -coord.lower};
    } else {
      jd.limit = literature[JointIndexFromName(jm.joint)];
    }
    if (coord.locked && b.options.honour_locked) {
      jd.limit = JointLimit{sign * coord.default_value, sign * coord.default_value};
    }
    seg->joints.push_back(jd);
    OsimJointReport& rep = b.reports[JointIndexFromName(jm.joint)];
    rep.joint = jm.joint;
    rep.coordinate = coordinate;
    rep.osim_joint = j.name;
    rep.sign = sign;
    rep.sign_from_axis = jm.sign == 0;
    rep.exact = exact;
    rep.locked = coord.locked;
    rep.limit = jd.limit;
  }
}

// Segment k > 0 from its joint to its parent segment, exact or approximated by a fixed axis.
void BuildSegment(OsimBuild& b, int k, const std::array<JointLimit, kNumJoints>& literature) {
  SegmentBuild& s = b.segs[k];
  const SegmentBuild& p = b.segs[s.parent];
  const Joint& j = b.JointTo(s.body);
  if (j.parent_body != p.body) {
    ThrowInputError(j.where, "joint '" + j.name + "' connects '" + s.body + "' to '" + j.parent_body + "', expected '" +
                                 p.body + "' (segment " + p.name + ")");
  }
  const std::vector<std::string> mapped = MappedCoordinates(b, j);
  std::string why;
  const bool exact = IsExactJoint(b, j, &why);
  const Rigid3d parent_from_body = Rigid3d(Matrix3d::Identity(), -p.origin_in_body);  // S_p from B_p
  const JointFrame frame =
      exact ? ExactJointFrame(b, j, parent_from_body) : FixedAxisJointFrame(b, k, j, mapped, why, parent_from_body);
  s.origin_in_body = frame.origin_in_body;
  SegmentDefinition seg;
  seg.name = s.name;
  seg.parent = p.name;
  // Into our axes.
  seg.origin_in_parent = b.A * frame.origin;
  const Matrix3d r0_ours = b.A * frame.r0 * b.A.transpose();
  seg.rotation_in_parent = LogSO3(r0_ours);
  s.pelvis_from_segment_rotation = p.pelvis_from_segment_rotation * r0_ours;
  s.origin_in_pelvis = p.origin_in_pelvis + p.pelvis_from_segment_rotation * seg.origin_in_parent;
  AddSegmentJoints(b, k, j, frame, exact, literature, &seg);
  if (frame.approximation) b.summary.approximations.push_back(*frame.approximation);
  b.def.segments.push_back(seg);
}

// Every mapped coordinate must be met on our segments' joints; the joints and coordinates left out,
// and the notes on what is not read.
void SummarizeJoints(OsimBuild& b) {
  for (const auto& jm : b.options.joints) {
    if (!b.used_coordinates.count(jm.coordinate)) {
      const Coordinate& c = b.m.coordinates.at(jm.coordinate);
      ThrowInputError(b.file, "coordinate '" + jm.coordinate + "' (for " + jm.joint + ") belongs to joint '" + c.joint +
                                  "', which is not between the segments of OsimReadOptions::segments");
    }
  }
  b.summary.joints = b.reports;
  for (const std::string& child : b.m.joint_order) {
    const Joint& j = b.m.joints_by_child.at(child);
    if (!b.segment_of_body.count(j.child_body)) {
      b.summary.ignored_joints.push_back(j.name + " (" + j.type + ")");
      b.summary.ignored_coordinates.insert(b.summary.ignored_coordinates.end(), j.coordinates.begin(), j.coordinates.end());
    }
  }
  if (b.m.has_constraints) {
    b.summary.notes.push_back("constraints ignored (e.g. the patella's CoordinateCouplerConstraint of knee_angle_beta)");
  }
  b.summary.notes.push_back("the root joint is replaced by world_from_pelvis (pelvis_from_opensim_pelvis relates the frames)");
}

// The markers (all, or OsimReadOptions::marker_names): those on kept bodies as ours and as the exact
// chain's (on their free welded body, if any), the others dropped.
void ReadMarkers(OsimBuild& b) {
  std::set<std::string> wanted(b.options.marker_names.begin(), b.options.marker_names.end());
  std::set<std::string> found;
  for (const Marker& mk : b.m.markers) {
    const auto it = b.segment_of_body.find(mk.body);
    if (!wanted.empty() && !wanted.count(mk.name)) continue;
    found.insert(mk.name);
    if (it == b.segment_of_body.end()) {
      if (!wanted.empty()) {
        ThrowInputError(b.file, "marker '" + mk.name + "' is on body '" + mk.body + "', which is not kept");
      }
      b.summary.markers_dropped.emplace_back(mk.name, mk.body);
      continue;
    }
    const SegmentBuild& s = b.segs[it->second];
    Vector3d in_body = mk.location;
    if (mk.body != s.body) in_body = s.body_from_welded.at(mk.body) * in_body;
    MarkerDefinition md;
    md.name = mk.name;
    md.segment = s.name;
    md.offset = b.A * (in_body - s.origin_in_body);
    b.def.markers.push_back(md);
    int free_body = -1;  // index among free_welded
    for (size_t f = 0; f < b.free_welded.size(); ++f) {
      if (b.free_welded[f].body == mk.body) free_body = static_cast<int>(f);
    }
    if (free_body >= 0) {
      b.chain_markers.push_back({b.num_segments + free_body, mk.location});
      b.summary.markers_on_extra_bodies.push_back(mk.name);
    } else {
      b.chain_markers.push_back({it->second, in_body});
    }
    b.summary.markers_kept.push_back(mk.name);
    if (!mk.fixed) b.summary.markers_not_fixed.push_back(mk.name);
  }
  for (const std::string& w : wanted) {
    if (!found.count(w)) ThrowInputError(b.file, "marker '" + w + "' (OsimReadOptions::marker_names) is not in the MarkerSet");
  }
}

// A point of segment `segment`'s body (OpenSim coordinates) in our pelvis frame at the zero pose.
Vector3d PointOfBody(const OsimBuild& b, const std::string& segment, const Vector3d& in_body) {
  const SegmentBuild& s = b.segs[b.SegmentIndex(segment)];
  return Vector3d(s.origin_in_pelvis + s.pelvis_from_segment_rotation * (b.A * (in_body - s.origin_in_body)));
}

// Measures for the surface, from the joint centres at the zero pose (our pelvis frame); fills b.sides.
AnthropometricMeasures SurfaceMeasures(OsimBuild& b) {
  auto centre_of = [&](const std::string& segment) {
    const int k = b.SegmentIndex(segment);
    LEGTRACK_CHECK(k >= 0) << segment;
    return b.segs[k].origin_in_pelvis;
  };
  bool standard = true;
  for (const char* name : {"thigh_r", "thigh_l", "shank_r", "shank_l", "talus_r", "talus_l", "foot_r", "foot_l"}) {
    standard = standard && b.SegmentIndex(name) > 0;
  }
  if (!standard) {
    ThrowInputError("osim read options", "the segments must be named as the generator's (thigh_r, shank_r, talus_r, foot_r and _l)",
                    "The surface is generated per segment name");
  }
  AnthropometricMeasures measures;
  double thigh = 0, shank = 0, ankle_height = 0, foot = 0;
  for (int side = 0; side < 2; ++side) {
    const std::string sx = side ? "_l" : "_r";
    SurfaceSide& sd = b.sides[side];
    sd.hip = centre_of("thigh" + sx);
    sd.knee = centre_of("shank" + sx);
    sd.ankle = centre_of("talus" + sx);
    const SegmentBuild& f = b.segs[b.SegmentIndex("foot" + sx)];
    sd.heel = PointOfBody(b, "foot" + sx, Vector3d::Zero());
    sd.toes = sd.heel + Vector3d(0.2, 0, 0);
    if (!f.body_from_welded.empty()) sd.toes = PointOfBody(b, "foot" + sx, f.body_from_welded.begin()->second.translation);
    thigh += 0.5 * (sd.knee - sd.hip).norm();
    shank += 0.5 * (sd.ankle - sd.knee).norm();
    ankle_height += 0.5 * (sd.ankle.z() - std::min(sd.heel.z(), sd.toes.z()));
    foot += 0.5 * 1.45 * (sd.toes - sd.heel).norm();
  }
  measures.thigh_length = thigh;
  measures.shank_length = shank;
  measures.ankle_height = ankle_height;
  measures.foot_length = foot;
  measures.hip_width = (b.sides[0].hip - b.sides[1].hip).norm();
  measures.height = (thigh + shank + ankle_height) / 0.53;
  double mass = 0;
  for (const auto& [body, kg] : b.m.body_mass) mass += kg;
  if (mass > 10.0 && mass < 300.0) {
    measures.mass = mass;
  } else {
    b.summary.notes.push_back("body masses missing or implausible: the surface uses 70 kg");
  }
  measures.Validate(b.file + ": segment lengths give invalid measures for the surface");
  return measures;
}

// Index of segment `name` in the generated model, -1 if absent.
int GeneratedIndex(const LegModelDefinition& generated, const std::string& name) {
  for (size_t k = 0; k < generated.segments.size(); ++k) {
    if (generated.segments[k].name == name) return static_cast<int>(k);
  }
  return -1;
}

// Where each generated segment's surface goes on ours: the thigh and shank along our bones, the foot
// turned to our foot's forward direction (the other segments stay).
std::vector<Rigid3d> GeneratedPlacement(const OsimBuild& b, const LegModelDefinition& generated) {
  std::vector<Rigid3d> placement(generated.segments.size());
  auto g_index = [&](const std::string& name) { return GeneratedIndex(generated, name); };
  for (int side = 0; side < 2; ++side) {
    const std::string sx = side ? "_l" : "_r";
    const SurfaceSide& sd = b.sides[side];
    const Vector3d g_hip = generated.segments[g_index("thigh" + sx)].origin_in_parent;
    const Vector3d g_knee = g_hip + generated.segments[g_index("shank" + sx)].origin_in_parent;
    const Vector3d g_ankle = g_knee + generated.segments[g_index("talus" + sx)].origin_in_parent;
    auto place = [](const Vector3d& from_origin, const Vector3d& from_dir, const Vector3d& to_origin,
                    const Vector3d& to_dir) {
      const Matrix3d r = Eigen::Quaterniond::FromTwoVectors(from_dir, to_dir).toRotationMatrix();
      return Rigid3d(r, to_origin - r * from_origin);
    };
    placement[g_index("thigh" + sx)] = place(g_hip, g_knee - g_hip, sd.hip, sd.knee - sd.hip);
    placement[g_index("shank" + sx)] = place(g_knee, g_ankle - g_knee, sd.knee, sd.ankle - sd.knee);
    Vector3d forward = sd.toes - sd.heel;
    forward.z() = 0;
    if (forward.norm() < 1e-6) forward = Vector3d::UnitX();
    placement[g_index("foot" + sx)] = place(g_ankle, Vector3d::UnitX(), sd.ankle, forward);
  }
  return placement;
}

// The generated surface on our segments (vertices placed, floats as the mesh keeps them), and the
// standing height from its lowest foot vertex.
void AddGeneratedMesh(OsimBuild& b, const LegModelDefinition& generated, const std::vector<int>& ours_of_generated,
                      const std::vector<Rigid3d>& placement) {
  const auto& gm = generated.mesh;
  double lowest = 0;
  for (size_t i = 0; i < gm.vertices.size(); ++i) {
    const int g = gm.vertex_segment[i];
    const int ours = ours_of_generated[g];
    LEGTRACK_CHECK(ours >= 0) << generated.segments[g].name;
    const Vector3d v = placement[g] * gm.vertices[i];
    b.def.mesh.vertices.push_back(v.cast<float>().cast<double>());
    b.def.mesh.vertex_segment.push_back(ours);
    if (generated.segments[g].name.rfind("foot", 0) == 0) lowest = std::min(lowest, v.z());
  }
  b.def.mesh.triangles = gm.triangles;
  b.def.standing_height = -lowest;
}

// Shape parameters: reference lengths from the osim, girths from the generated surface.
void AddShapeParameters(OsimBuild& b, const LegModelDefinition& generated, const std::vector<int>& ours_of_generated) {
  for (size_t g = 0; g < generated.segments.size(); ++g) {
    const int ours = ours_of_generated[g];
    if (!generated.segments[g].scaling || ours < 0) continue;
    SegmentScaling sc = *generated.segments[g].scaling;
    const SegmentBuild& s = b.segs[ours];
    const std::string& name = s.name;
    const Matrix3d to_segment = s.pelvis_from_segment_rotation.transpose();
    const int side = name.size() > 2 && name.substr(name.size() - 2) == "_l" ? 1 : 0;
    const SurfaceSide& sd = b.sides[side];
    Vector3d axis;
    if (name == "pelvis") {
      axis = b.sides[1].hip - b.sides[0].hip;
    } else if (name.rfind("thigh", 0) == 0) {
      axis = sd.knee - sd.hip;
    } else if (name.rfind("shank", 0) == 0) {
      axis = sd.ankle - sd.knee;
    } else {
      axis = sd.toes - sd.heel;
    }
    sc.length = name.rfind("foot", 0) == 0 ? 1.45 * axis.norm() : axis.norm();
    sc.length_axis = (to_segment * axis).normalized();
    b.def.segments[ours].scaling = sc;
  }
}

// The surface of the generator for the osim's measures, placed on our segments, with its shape parameters.
void AddSurface(OsimBuild& b) {
  const AnthropometricMeasures measures = SurfaceMeasures(b);
  b.summary.measures = measures.Resolved();
  const LegModelDefinition generated = GenerateLegModelDefinition(measures, b.options.mesh);
  std::vector<int> ours_of_generated(generated.segments.size(), -1);
  for (size_t g = 0; g < generated.segments.size(); ++g) ours_of_generated[g] = b.SegmentIndex(generated.segments[g].name);
  AddGeneratedMesh(b, generated, ours_of_generated, GeneratedPlacement(b, generated));
  AddShapeParameters(b, generated, ours_of_generated);
  b.summary.notes.push_back("surface generated from the osim's segment lengths (model/model_generator.h), not bone geometry");
}

// A joint's transform axis in the chain, driven by no coordinate yet (held at its value at 0).
OsimChainKinematics::Data::Axis ChainAxis(const TransformAxis& a) {
  OsimChainKinematics::Data::Axis axis;
  axis.rotation = a.rotation;
  axis.axis = a.axis;
  axis.function = a.function;
  axis.constant = a.function.Value(0.0);
  return axis;
}

// The pelvis's own joint to ground, if the file has one (its axes driven by its own coordinates).
void AddChainRootJoint(const OsimBuild& b, OsimChainKinematics::Data* chain) {
  const auto root_joint = b.m.joints_by_child.find(b.segs[0].body);
  if (root_joint == b.m.joints_by_child.end() || !root_joint->second.read || root_joint->second.parent_body != "ground") {
    return;
  }
  const Joint& j = root_joint->second;
  chain->has_root_joint = true;
  chain->root_parent_offset = j.parent_offset;
  chain->root_child_offset_inverse = j.child_offset.Inverse();
  for (const TransformAxis& a : j.axes) chain->root_axes.emplace_back(a.coordinate, ChainAxis(a));
}

// The chain's bodies of our segments after the pelvis, their axes driven by our joints.
void AddChainSegmentBodies(const OsimBuild& b, OsimChainKinematics::Data* chain) {
  for (int k = 1; k < b.num_segments; ++k) {
    const Joint& j = b.JointTo(b.segs[k].body);
    OsimChainKinematics::Data::Body& body = chain->bodies[k];
    body.name = b.segs[k].body;
    body.parent = b.segs[k].parent;
    body.parent_offset = j.parent_offset;
    body.child_offset_inverse = j.child_offset.Inverse();
    for (const TransformAxis& a : j.axes) {
      OsimChainKinematics::Data::Axis axis = ChainAxis(a);
      const auto it = a.coordinate.empty() ? b.mapping_of_coordinate.end() : b.mapping_of_coordinate.find(a.coordinate);
      if (it != b.mapping_of_coordinate.end()) {
        axis.constant = 0.0;
        axis.joint = JointIndexFromName(b.options.joints[it->second].joint);
        axis.sign = b.reports[axis.joint].sign;
        if (std::find(body.own_joints.begin(), body.own_joints.end(), axis.joint) == body.own_joints.end()) {
          body.own_joints.push_back(axis.joint);
        }
      }
      body.axes.push_back(std::move(axis));
    }
    body.chain_joints = chain->bodies[body.parent].chain_joints;
    for (int joint : body.own_joints) body.chain_joints.push_back(joint);
  }
}

// The free welded bodies, driven by the extra coordinates.
void AddChainFreeWeldedBodies(const OsimBuild& b, OsimChainKinematics::Data* chain) {
  const std::vector<std::string>& extra = b.options.extra_coordinates;
  chain->extra_names = extra;
  for (const std::string& c : extra) {
    const Coordinate& coord = b.m.coordinates.at(c);
    chain->extra_limits.push_back(coord.upper > coord.lower ? JointLimit{coord.lower, coord.upper} : JointLimit{-M_PI, M_PI});
  }
  for (const FreeWelded& fw : b.free_welded) {
    const Joint& j = b.JointTo(fw.body);
    OsimChainKinematics::Data::Body body;
    body.name = fw.body;
    if (fw.parent_free >= 0) {
      body.parent = b.num_segments + fw.parent_free;
      body.parent_offset = j.parent_offset;
    } else {
      body.parent = fw.segment;
      body.parent_offset = j.parent_body == b.segs[fw.segment].body
                               ? j.parent_offset
                               : b.segs[fw.segment].body_from_welded.at(j.parent_body) * j.parent_offset;
    }
    body.child_offset_inverse = j.child_offset.Inverse();
    for (const TransformAxis& a : j.axes) {
      OsimChainKinematics::Data::Axis axis = ChainAxis(a);
      const auto e = std::find(extra.begin(), extra.end(), a.coordinate);
      if (!a.coordinate.empty() && e != extra.end()) {
        axis.constant = 0.0;
        axis.extra = static_cast<int>(e - extra.begin());
        if (std::find(body.own_extra.begin(), body.own_extra.end(), axis.extra) == body.own_extra.end()) {
          body.own_extra.push_back(axis.extra);
        }
      }
      body.axes.push_back(std::move(axis));
    }
    body.chain_joints = chain->bodies[body.parent].chain_joints;
    body.chain_extra = chain->bodies[body.parent].chain_extra;
    for (int e : body.own_extra) body.chain_extra.push_back(e);
    chain->bodies.push_back(std::move(body));
  }
}

// The exact OpenSim kinematics of what was read (OsimChainKinematics).
std::shared_ptr<OsimChainKinematics::Data> BuildChain(const OsimBuild& b, const Document& doc) {
  auto chain = std::make_shared<OsimChainKinematics::Data>();
  chain->file = b.file;
  chain->sha256 = Sha256OfBytes(doc.text());
  chain->reading = b.options.function_reading;
  chain->pelvis_from_opensim_pelvis = b.summary.pelvis_from_opensim_pelvis;
  chain->markers = b.chain_markers;
  chain->bodies.resize(b.num_segments);
  chain->bodies[0].name = b.segs[0].body;
  for (int joint = 0; joint < kNumJoints; ++joint) {
    chain->coordinate_of_joint[joint] = b.reports[joint].coordinate;
    chain->sign_of_joint[joint] = b.reports[joint].sign;
  }
  AddChainRootJoint(b, chain.get());
  AddChainSegmentBodies(b, chain.get());
  AddChainFreeWeldedBodies(b, chain.get());
  return chain;
}

LegModelDefinition BuildOsim(const Document& doc, const OsimReadOptions& options, OsimReadSummary* summary_out,
                             std::shared_ptr<OsimChainKinematics::Data>* chain_out) {
  options.Validate();
  OsimBuild b(doc, options);
  b.summary.file = b.file;
  b.summary.model_name = b.m.name;
  b.summary.document_version = b.m.version;
  if (options.function_reading == OsimFunctionReading::kNimble) ApplyNimbleReading(b);
  ReadSegmentBodies(b);
  ReadWeldedBodies(b);
  MapCoordinates(b);
  PlacePelvisOrigin(b);
  b.def.name = b.m.name.empty() ? "osim" : b.m.name;
  {
    SegmentDefinition pelvis;
    pelvis.name = b.segs[0].name;
    b.def.segments.push_back(pelvis);
  }
  const auto literature = LiteratureJointLimits();
  for (int k = 1; k < b.num_segments; ++k) BuildSegment(b, k, literature);
  SummarizeJoints(b);
  ReadMarkers(b);
  AddSurface(b);
  if (chain_out) *chain_out = BuildChain(b, doc);
  if (summary_out) *summary_out = b.summary;
  return b.def;
}

}  // namespace

LegModelDefinition ReadOsimLegModelDefinition(const std::filesystem::path& path, const OsimReadOptions& options,
                                              OsimReadSummary* summary) {
  return BuildOsim(Document(path), options, summary, nullptr);
}

OsimLegModelAndChain ReadOsimLegModelAndChain(const std::filesystem::path& path, const OsimReadOptions& options,
                                              OsimReadSummary* summary) {
  return ReadOsimLegModelAndChain(path, ReadFileToString(path), options, summary);
}

OsimLegModelAndChain ReadOsimLegModelAndChain(const std::filesystem::path& path, std::string text,
                                              const OsimReadOptions& options, OsimReadSummary* summary) {
  std::shared_ptr<OsimChainKinematics::Data> chain;
  LegModelDefinition def = BuildOsim(Document(path, std::move(text)), options, summary, &chain);
  return OsimLegModelAndChain{LegModel::FromDefinition(std::move(def), path.string()), OsimChainKinematics(chain)};
}

LegModel ReadOsimLegModel(const std::filesystem::path& path, const OsimReadOptions& options, OsimReadSummary* summary) {
  return LegModel::FromDefinition(ReadOsimLegModelDefinition(path, options, summary), path.string());
}

OsimIkSetup ReadOsimIkSetup(const std::filesystem::path& path) {
  const Document doc(path);
  OsimIkSetup setup;
  setup.file = doc.file();
  setup.sha256 = Sha256OfBytes(doc.text());
  pugi::xml_node root = doc.doc().child("OpenSimDocument");
  pugi::xml_node tool = root ? root.child("InverseKinematicsTool") : doc.doc().child("InverseKinematicsTool");
  if (!tool) ThrowInputError(doc.file(), "no <InverseKinematicsTool> element", "Is this an OpenSim IK setup file?");
  setup.model_file = Trimmed(tool.child_value("model_file"));
  setup.marker_file = Trimmed(tool.child_value("marker_file"));
  if (tool.child("time_range")) {
    const std::vector<double> range = Numbers(doc, tool, "time_range", 2);
    setup.start_time = range[0];
    setup.end_time = range[1];
  }
  const pugi::xml_node objects = tool.child("IKTaskSet").child("objects");
  for (pugi::xml_node t = objects.first_child(); t; t = t.next_sibling()) {
    if (t.type() != pugi::node_element) continue;
    const std::string type = t.name();
    const std::string name = t.attribute("name").value();
    if (name.empty()) ThrowInputError(doc.Where(t), "task without a name");
    const double weight = t.child("weight") ? Numbers(doc, t, "weight", 1)[0] : 1.0;
    const bool apply = !t.child("apply") || Trimmed(t.child_value("apply")) == "true";
    if (type == "IKMarkerTask") {
      setup.marker_tasks.push_back({name, weight, apply});
    } else if (type == "IKCoordinateTask") {
      OsimIkCoordinateTask c;
      c.name = name;
      c.weight = weight;
      c.apply = apply;
      c.value_type = Trimmed(t.child_value("value_type"));
      if (t.child("value")) c.value = Numbers(doc, t, "value", 1)[0];
      setup.coordinate_tasks.push_back(c);
    }
  }
  return setup;
}

MarkerSet WithOsimIkWeights(const MarkerSet& set, const OsimIkSetup& setup, std::vector<std::string>* unmatched) {
  MarkerSet out = set;
  std::vector<bool> named(out.markers.size(), false);
  if (unmatched) unmatched->clear();
  for (const OsimIkMarkerTask& task : setup.marker_tasks) {
    int entry = -1;
    for (size_t i = 0; i < out.markers.size() && entry < 0; ++i) {
      const MarkerSetEntry& e = out.markers[i];
      if (e.name == task.name || std::find(e.aliases.begin(), e.aliases.end(), task.name) != e.aliases.end()) {
        entry = static_cast<int>(i);
      }
    }
    if (entry < 0) {
      if (task.apply && unmatched) unmatched->push_back(task.name);
      continue;
    }
    MarkerSetEntry& e = out.markers[entry];
    named[entry] = true;
    if (e.static_only) continue;
    e.weight = task.apply ? task.weight : 0.0;
    if (task.apply && task.weight > 0) e.is_virtual = false;
  }
  for (size_t i = 0; i < out.markers.size(); ++i) {
    if (!named[i] && !out.markers[i].static_only) out.markers[i].weight = 0.0;
  }
  out.description += " (IK weights from " + setup.file + ")";
  return out;
}

}  // namespace legtrack
