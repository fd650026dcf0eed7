#include "model/model_generator.h"

#include <cmath>
#include <functional>
#include <utility>
#include <vector>

#include "core/error.h"
#include "core/option_fields.h"

namespace legtrack {
namespace {

using Eigen::Vector3d;

// Piecewise-linear profile over t in [0, 1].
class Profile {
 public:
  Profile(std::initializer_list<std::pair<double, double>> knots) : knots_(knots) {}
  double operator()(double t) const {
    if (t <= knots_.front().first) return knots_.front().second;
    for (size_t i = 1; i < knots_.size(); ++i) {
      if (t <= knots_[i].first) {
        const auto& [t0, v0] = knots_[i - 1];
        const auto& [t1, v1] = knots_[i];
        return v0 + (v1 - v0) * (t - t0) / (t1 - t0);
      }
    }
    return knots_.back().second;
  }

 private:
  std::vector<std::pair<double, double>> knots_;
};

// Perimeter of an ellipse with semi-axes a, b (Ramanujan's second approximation, error < 1e-9 here).
double EllipsePerimeter(double a, double b) {
  const double h = (a - b) * (a - b) / ((a + b) * (a + b));
  return M_PI * (a + b) * (1.0 + 3.0 * h / (10.0 + std::sqrt(4.0 - 3.0 * h)));
}

// A closed tube around a centre curve from t = 0 to 1: cross-section at t is
//   centre(t) + ru(t) cos(phi) u + r_v(t) sin(phi) v,  r_v = rv_up for sin >= 0, rv_down below,
// with u x v along the curve (start to end) so that the triangles face outward. The radii are
// multiplied by a rounding factor that closes the tube smoothly onto an apex at each end.
struct Tube {
  Vector3d u, v;
  std::function<Vector3d(double)> centre;
  std::function<double(double)> ru, rv_up, rv_down;

  static double Rounding(double t) { return std::sqrt(std::max(0.0, 1.0 - std::pow(2.0 * t - 1.0, 8))); }

  Vector3d Surface(double t, double phi) const {
    const double f = Rounding(t);
    const double s = std::sin(phi);
    return centre(t) + f * ru(t) * std::cos(phi) * u + f * (s >= 0 ? rv_up(t) : rv_down(t)) * s * v;
  }
};

// Appends the tube's closed surface, bound to `segment`.
void AddTube(const Tube& tube, int rings, int around, int segment, SurfaceMesh* mesh) {
  const int base = static_cast<int>(mesh->vertices.size());
  auto add = [&](const Vector3d& p) {
    mesh->vertices.push_back(p);
    mesh->vertex_segment.push_back(segment);
  };
  add(tube.centre(0.0));
  for (int r = 0; r < rings; ++r) {
    const double t = (r + 0.5) / rings;
    // phi in (-pi, pi]: sin(-x) = -sin(x) exactly, so sections symmetric about u stay exactly so.
    for (int k = 0; k < around; ++k) {
      add(tube.Surface(t, 2 * k <= around ? 2.0 * M_PI * k / around : -2.0 * M_PI * (around - k) / around));
    }
  }
  add(tube.centre(1.0));
  auto ring = [&](int r, int k) { return base + 1 + r * around + (k % around); };
  const int apex_end = base + 1 + rings * around;
  for (int k = 0; k < around; ++k) mesh->triangles.push_back({base, ring(0, k + 1), ring(0, k), segment});
  for (int r = 0; r + 1 < rings; ++r) {
    for (int k = 0; k < around; ++k) {
      mesh->triangles.push_back({ring(r, k), ring(r, k + 1), ring(r + 1, k + 1), segment});
      mesh->triangles.push_back({ring(r, k), ring(r + 1, k + 1), ring(r + 1, k), segment});
    }
  }
  for (int k = 0; k < around; ++k) mesh->triangles.push_back({apex_end, ring(rings - 1, k), ring(rings - 1, k + 1), segment});
}

Vector3d Mirror(const Vector3d& p) { return Vector3d(p.x(), -p.y(), p.z()); }

// Adds +0 so that no -0 reaches the model file.
Vector3d Clean(const Vector3d& v) { return v + Vector3d::Zero(); }

// Through a volatile float: GCC 12.2 at -O2 miscompiles a vectorised loop of (double)(float)x
// over 3-double structs (elements past the first few hundred were left unrounded).
double RoundToFloat(double x) {
  volatile float f = static_cast<float>(x);
  return f;
}
Vector3d RoundToFloat(const Vector3d& p) {
  return Vector3d(RoundToFloat(p.x()), RoundToFloat(p.y()), RoundToFloat(p.z()));
}

// gait2354 axes converted to our frame: ours = (x, -z, y) of OpenSim's.
Vector3d FromOpenSim(double x, double y, double z) { return Vector3d(x, -z, y); }

// Everything of one side, built for the right leg (y < 0) and mirrored for the left.
struct LegSide {
  Tube thigh, shank, foot;
  Vector3d hip, knee, ankle, subtalar;  // joint centres, pelvis frame at the zero pose
};

}  // namespace

void MeshGeneratorOptions::Validate(const std::string& where) const {
  auto fail = [&](const std::string& field, int value, const std::string& rule) {
    ThrowInputError((where.empty() ? "" : where + ": ") + "MeshGeneratorOptions." + field + " = " + std::to_string(value),
                    rule);
  };
  if (points_around < 6 || points_around > 256) fail("points_around", points_around, "must be in [6, 256]");
  const std::pair<const char*, int> rings[] = {
      {"pelvis_rings", pelvis_rings}, {"thigh_rings", thigh_rings}, {"shank_rings", shank_rings}, {"foot_rings", foot_rings}};
  for (const auto& [name, value] : rings) {
    if (value < 3 || value > 200) fail(name, value, "must be in [3, 200]");
  }
}

void VisitFields(MeshGeneratorOptions& m, OptionVisitor& v) {
  v.Field({"points_around", "Vertices per cross-section"}, &m.points_around);
  v.Field({"pelvis_rings", "Cross-sections of the pelvis"}, &m.pelvis_rings);
  v.Field({"thigh_rings", "Cross-sections per thigh"}, &m.thigh_rings);
  v.Field({"shank_rings", "Cross-sections per shank"}, &m.shank_rings);
  v.Field({"foot_rings", "Cross-sections per foot"}, &m.foot_rings);
}

LegModelDefinition GenerateLegModelDefinition(const AnthropometricMeasures& input,
                                              const MeshGeneratorOptions& options) {
  input.Validate();
  options.Validate();
  const AnthropometricMeasures m = input.Resolved();
  const double h_scale = m.height / 1.75;  // for the few absolute offsets below
  const double w = m.hip_width, lt = m.thigh_length, ls = m.shank_length, ha = m.ankle_height;
  const double lf = m.foot_length;
  const double standing = lt + ls + ha;
  const double floor_z = -standing;

  LegSide leg;
  leg.hip = Vector3d(0, -w / 2, 0);
  leg.knee = leg.hip + Vector3d(0, 0, -lt);
  leg.ankle = leg.knee + Vector3d(0, 0, -ls);
  // gait2354 subtalar location in the talus (-0.04877, -0.04195, 0.00792) m for a 0.26 m foot.
  leg.subtalar = leg.ankle + FromOpenSim(-0.04877, -0.04195, 0.00792) * (lf / 0.26);

  // Thigh: from above the hip centre (inside the pelvis) to below the knee centre; the flesh lies
  // lateral of the hip centre at the top. Circumference profile relative to mid-thigh girth.
  {
    const Vector3d top = leg.hip + Vector3d(0, -0.025 * h_scale, 0.10 * lt);
    const Vector3d bottom = leg.knee + Vector3d(0, 0, -0.05 * lt);
    const Profile girth{{0.0, 1.12}, {0.5, 1.0}, {0.85, 0.76}, {1.0, 0.72}};
    const double g = m.thigh_girth;
    leg.thigh.u = Vector3d::UnitX();
    leg.thigh.v = -Vector3d::UnitY();  // x cross -y = -z: along the thigh, downward
    leg.thigh.centre = [top, bottom](double t) { return Vector3d(top + t * (bottom - top)); };
    leg.thigh.ru = [girth, g](double t) { return g * girth(t) / (2 * M_PI); };
    leg.thigh.rv_up = leg.thigh.ru;
    leg.thigh.rv_down = leg.thigh.ru;
  }
  // Shank: knee to just below the ankle centre; calf bulge behind, relative to the calf girth.
  {
    const Vector3d top = leg.knee + Vector3d(0, 0, 0.06 * ls);
    const Vector3d bottom = leg.ankle + Vector3d(0, 0, -0.03 * ls);
    const Profile girth{{0.0, 0.98}, {0.25, 1.0}, {0.5, 0.88}, {0.8, 0.64}, {1.0, 0.60}};
    const double g = m.shank_girth;
    const double bulge = 0.012 * h_scale;
    leg.shank.u = Vector3d::UnitX();
    leg.shank.v = -Vector3d::UnitY();
    leg.shank.centre = [top, bottom, bulge](double t) {
      return Vector3d(top + t * (bottom - top) - bulge * std::sin(M_PI * t) * Vector3d::UnitX());
    };
    leg.shank.ru = [girth, g](double t) { return g * girth(t) / (2 * M_PI); };
    leg.shank.rv_up = leg.shank.ru;
    leg.shank.rv_down = leg.shank.ru;
  }
  // Foot: heel (23% of the foot length behind the ankle) to toe tip, sole flat on the floor.
  {
    const double heel_x = leg.ankle.x() - 0.23 * lf, toe_x = leg.ankle.x() + 0.77 * lf;
    const Profile half_width{{0.0, 0.62}, {0.2, 0.72}, {0.5, 0.88}, {0.72, 1.0}, {0.9, 0.9}, {1.0, 0.72}};
    const Profile height{{0.0, 0.85}, {0.23, 1.25}, {0.5, 0.95}, {0.75, 0.58}, {1.0, 0.42}};
    const double b = m.foot_breadth / 2, y = leg.ankle.y();
    // Below the centre line the section is flatter (the sole), above it the dorsum.
    constexpr double kSoleFraction = 0.35;
    leg.foot.u = Vector3d::UnitY();
    leg.foot.v = Vector3d::UnitZ();  // y cross z = x: along the foot, forward
    leg.foot.centre = [=](double t) {
      return Vector3d(heel_x + t * (toe_x - heel_x), y, floor_z + kSoleFraction * ha * height(t));
    };
    leg.foot.ru = [=](double t) { return b * half_width(t); };
    leg.foot.rv_up = [=](double t) { return (1.0 - kSoleFraction) * ha * height(t); };
    leg.foot.rv_down = [=](double t) { return kSoleFraction * ha * height(t); };
  }
  // Pelvis (lower torso): crotch to waist, elliptical horizontal sections wider than deep.
  Tube pelvis;
  const double pelvis_bottom = -0.09 * h_scale, pelvis_top = 0.20 * h_scale;
  {
    const Profile girth{{0.0, 0.80}, {0.31, 1.0}, {0.6, 0.93}, {1.0, 0.82}};
    constexpr double kDepthOverWidth = 0.70;
    const double g = m.pelvis_girth;
    const double unit_perimeter = EllipsePerimeter(1.0, kDepthOverWidth);
    pelvis.u = Vector3d::UnitX();
    pelvis.v = Vector3d::UnitY();  // x cross y = z: upward
    pelvis.centre = [=](double t) {
      return Vector3d(-0.02 * h_scale, 0.0, pelvis_bottom + t * (pelvis_top - pelvis_bottom));
    };
    pelvis.ru = [=](double t) { return kDepthOverWidth * g * girth(t) / unit_perimeter; };
    pelvis.rv_up = [=](double t) { return g * girth(t) / unit_perimeter; };
    pelvis.rv_down = pelvis.rv_up;
  }

  // Segments and joints.
  LegModelDefinition def;
  def.name = "parametric";
  def.standing_height = standing;
  def.anthropometry = m;
  const auto limits = LiteratureJointLimits();
  const Eigen::Matrix3d M = Vector3d(1, -1, 1).asDiagonal();
  auto joint = [&](int index, const Vector3d& axis_right, bool left) {
    JointDefinition j;
    j.name = std::string(kJointNames[index]);
    j.axis = Clean(left ? Vector3d(-(M * axis_right)) : axis_right);
    j.limit = limits[index];
    return j;
  };
  // Foot girth reference: the perimeter of the section at the ball of the foot (t = 0.72).
  const double foot_girth = [&] {
    double length = 0;
    const int n = 720;
    for (int k = 0; k < n; ++k) {
      length += (leg.foot.Surface(0.72, 2 * M_PI * (k + 1) / n) - leg.foot.Surface(0.72, 2 * M_PI * k / n)).norm();
    }
    return length;
  }();

  SegmentDefinition pelvis_segment;
  pelvis_segment.name = "pelvis";
  pelvis_segment.scaling = SegmentScaling{Vector3d::UnitY(), w, m.pelvis_girth};
  def.segments.push_back(pelvis_segment);
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 1;
    const std::string suffix = left ? "_l" : "_r";
    const int j0 = left ? kHipFlexionL : kHipFlexionR;
    auto at = [&](const Vector3d& p) { return left ? Mirror(p) : p; };
    SegmentDefinition thigh{"thigh" + suffix, "pelvis", Clean(at(leg.hip)), Vector3d::Zero(), {}, {}};
    thigh.joints = {joint(j0 + 0, Vector3d(0, -1, 0), left), joint(j0 + 1, Vector3d(1, 0, 0), left),
                    joint(j0 + 2, Vector3d(0, 0, 1), left)};
    thigh.scaling = SegmentScaling{Clean(-Vector3d::UnitZ()), lt, m.thigh_girth};
    SegmentDefinition shank{"shank" + suffix, thigh.name, Vector3d(0, 0, -lt), Vector3d::Zero(), {}, {}};
    shank.joints = {joint(j0 + 3, Vector3d(0, 1, 0), left)};
    shank.scaling = SegmentScaling{Clean(-Vector3d::UnitZ()), ls, m.shank_girth};
    SegmentDefinition talus{"talus" + suffix, shank.name, Vector3d(0, 0, -ls), Vector3d::Zero(), {}, {}};
    talus.joints = {joint(j0 + 4, FromOpenSim(-0.10501355, -0.17402245, 0.97912632), left)};
    SegmentDefinition foot{"foot" + suffix, talus.name, Clean(at(leg.subtalar - leg.ankle)), Vector3d::Zero(), {}, {}};
    foot.joints = {joint(j0 + 5, FromOpenSim(0.78717961, 0.60474746, -0.12094949), left)};
    foot.scaling = SegmentScaling{Vector3d::UnitX(), lf, foot_girth};
    for (auto* s : {&thigh, &shank, &talus, &foot}) def.segments.push_back(*s);
  }
  auto segment_index = [&](const std::string& name) {
    for (size_t k = 0; k < def.segments.size(); ++k) {
      if (def.segments[k].name == name) return static_cast<int>(k);
    }
    return -1;
  };

  // Surfaces: pelvis, then per side thigh, shank, foot. Left = mirror of right, winding reversed.
  AddTube(pelvis, options.pelvis_rings, options.points_around, 0, &def.mesh);
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 1;
    const std::string suffix = left ? "_l" : "_r";
    const size_t first_vertex = def.mesh.vertices.size(), first_triangle = def.mesh.triangles.size();
    AddTube(leg.thigh, options.thigh_rings, options.points_around, segment_index("thigh" + suffix), &def.mesh);
    AddTube(leg.shank, options.shank_rings, options.points_around, segment_index("shank" + suffix), &def.mesh);
    AddTube(leg.foot, options.foot_rings, options.points_around, segment_index("foot" + suffix), &def.mesh);
    if (left) {
      for (size_t i = first_vertex; i < def.mesh.vertices.size(); ++i) def.mesh.vertices[i] = Mirror(def.mesh.vertices[i]);
      for (size_t t = first_triangle; t < def.mesh.triangles.size(); ++t) std::swap(def.mesh.triangles[t][1], def.mesh.triangles[t][2]);
    }
  }
  for (auto& p : def.mesh.vertices) p = RoundToFloat(p);

  // Markers on the surface, offsets in the segment frames (parallel to the pelvis frame at zero).
  auto origin_of = [&](const std::string& segment) {
    Vector3d origin = Vector3d::Zero();
    for (int k = segment_index(segment); k > 0;) {
      origin += def.segments[k].origin_in_parent;
      k = segment_index(def.segments[k].parent);
    }
    return origin;
  };
  const double deg = M_PI / 180.0;
  const double asis_t = (0.07 * h_scale - pelvis_bottom) / (pelvis_top - pelvis_bottom);
  const double psis_t = (0.11 * h_scale - pelvis_bottom) / (pelvis_top - pelvis_bottom);
  const double knee_t_thigh = (leg.thigh.centre(0).z() - leg.knee.z()) / (leg.thigh.centre(0).z() - leg.thigh.centre(1).z());
  const double ankle_t_shank = (leg.shank.centre(0).z() - leg.ankle.z()) / (leg.shank.centre(0).z() - leg.shank.centre(1).z());
  struct RightMarker {
    const char* name;
    const char* segment;
    Vector3d point;  // right side, pelvis frame
  };
  const RightMarker right_markers[] = {
      {"ASI", "pelvis", pelvis.Surface(asis_t, -35 * deg)},
      {"PSI", "pelvis", pelvis.Surface(psis_t, -168 * deg)},
      {"THI", "thigh", leg.thigh.Surface(0.55, 90 * deg)},
      {"KNE", "thigh", leg.thigh.Surface(knee_t_thigh, 90 * deg)},
      {"TIB", "shank", leg.shank.Surface(0.55, 90 * deg)},
      {"ANK", "shank", leg.shank.Surface(ankle_t_shank, 90 * deg)},
      {"HEE", "foot", leg.foot.centre(0.0)},
      {"TOE", "foot", leg.foot.Surface(0.75, 90 * deg)},
  };
  for (int side = 0; side < 2; ++side) {
    const bool left = side == 1;
    for (const auto& rm : right_markers) {
      MarkerDefinition mk;
      mk.name = std::string(left ? "L" : "R") + rm.name;
      const bool on_pelvis = std::string(rm.segment) == "pelvis";
      mk.segment = on_pelvis ? "pelvis" : std::string(rm.segment) + (left ? "_l" : "_r");
      const Vector3d point = left ? Mirror(rm.point) : rm.point;
      mk.offset = Clean(point - origin_of(mk.segment));
      def.markers.push_back(mk);
    }
  }
  return def;
}

LegModel GenerateLegModel(const AnthropometricMeasures& measures, const MeshGeneratorOptions& options) {
  return LegModel::FromDefinition(GenerateLegModelDefinition(measures, options), "generated model");
}

}  // namespace legtrack
