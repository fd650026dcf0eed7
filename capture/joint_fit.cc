#include "capture/joint_fit.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>

#include "core/csv.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/text.h"

namespace legtrack {

void SphereCylinderFitOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    ThrowInputError("joint_fit." + field + " = " + value, rule);
  };
  if (iterations < 1) fail("iterations", std::to_string(iterations), "must be >= 1");
  for (const auto& [name, v] : {std::pair<const char*, double>{"sphere_smoothing", sphere_smoothing},
                                {"cylinder_keep_centre", cylinder_keep_centre},
                                {"cylinder_axis_smoothing", cylinder_axis_smoothing},
                                {"cylinder_point_smoothing", cylinder_point_smoothing},
                                {"min_variability", min_variability}}) {
    if (!(v >= 0.0) || !std::isfinite(v)) fail(name, FormatDouble(v), "must be a finite number >= 0");
  }
  for (const auto& [name, v] : {std::pair<const char*, double>{"sphere_score", sphere_score},
                                {"cylinder_score", cylinder_score},
                                {"max_sphere_weight", max_sphere_weight},
                                {"max_cylinder_weight", max_cylinder_weight}}) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(name, FormatDouble(v), "must be a finite number > 0");
  }
}

std::string SphereFit::BriefReport() const {
  std::ostringstream s;
  s.precision(3);
  s << "sphere fit over " << CountOf(num_frames, "frame") << ": loss per frame " << initial_loss << " -> " << loss << " m^4";
  return s.str();
}

std::string CylinderFit::BriefReport() const {
  std::ostringstream s;
  s.precision(3);
  s << "cylinder fit over " << CountOf(num_frames, "frame") << ": loss per frame " << initial_loss << " -> " << loss << " m^4";
  return s.str();
}

namespace {

const Eigen::Vector3d kNaN3 = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());

// The data of a fit: the frames used (recording indices), whether each links to the one before (for
// smoothing), and per marker and used frame its position and whether it was observed.
struct FitData {
  std::vector<int> frames;
  std::vector<char> linked;
  std::vector<int> markers;                           // recording columns, observed at least once
  std::vector<int> marker_slot;                       // per given marker: index in `markers` or -1
  std::vector<std::vector<Eigen::Vector3d>> position;  // [t][j]
  std::vector<std::vector<bool>> observed;             // [t][j]
  // The observed (t, j) pairs in frame order, for the loss and gradient loops: frame t's
  // frame_count[t] from frame_begin[t] on, in marker order, each its marker slot and position
  // (coordinates apart); each frame's run padded to a multiple of kObservationLanes (slot 0 at the
  // origin) so that the vectorised terms need no scalar remainder.
  std::vector<int> frame_begin, frame_count;
  std::vector<int> observation_marker;
  std::vector<double> observation_x, observation_y, observation_z;
  int max_per_frame = 0;  // the longest padded run
};

constexpr int kObservationLanes = 8;
int PaddedCount(int n) { return (n + kObservationLanes - 1) / kObservationLanes * kObservationLanes; }

FitData GatherFitData(const MarkerRecording& recording, const std::vector<int>& markers, const std::vector<bool>& use,
                      int min_markers, const std::string& what) {
  FitData d;
  for (int f = 0; f < recording.NumFrames(); ++f) {
    if (!use[f]) continue;
    d.linked.push_back(!d.frames.empty() && d.frames.back() == f - 1);
    d.frames.push_back(f);
  }
  d.marker_slot.assign(markers.size(), -1);
  for (size_t i = 0; i < markers.size(); ++i) {
    const int m = markers[i];
    LEGTRACK_CHECK(m >= 0 && m < recording.NumMarkers()) << "marker column " << m;
    bool seen = false;
    for (int f : d.frames) seen = seen || recording.IsValid(f, m);
    if (!seen) continue;
    d.marker_slot[i] = static_cast<int>(d.markers.size());
    d.markers.push_back(m);
  }
  if (static_cast<int>(d.markers.size()) < min_markers) {
    ThrowInputError(recording.source().string(), "the " + what + " needs " + CountOf(min_markers, "marker") +
                                                     " observed in the frames used, got " +
                                                     std::to_string(d.markers.size()));
  }
  const int T = static_cast<int>(d.frames.size());
  d.position.assign(T, std::vector<Eigen::Vector3d>(d.markers.size(), Eigen::Vector3d::Zero()));
  d.observed.assign(T, std::vector<bool>(d.markers.size(), false));
  for (int t = 0; t < T; ++t) {
    d.frame_begin.push_back(static_cast<int>(d.observation_marker.size()));
    for (size_t j = 0; j < d.markers.size(); ++j) {
      if (!recording.IsValid(d.frames[t], d.markers[j])) continue;
      d.position[t][j] = recording.Position(d.frames[t], d.markers[j]);
      d.observed[t][j] = true;
      d.observation_marker.push_back(static_cast<int>(j));
      d.observation_x.push_back(d.position[t][j].x());
      d.observation_y.push_back(d.position[t][j].y());
      d.observation_z.push_back(d.position[t][j].z());
    }
    d.frame_count.push_back(static_cast<int>(d.observation_marker.size()) - d.frame_begin[t]);
    const int padded = PaddedCount(d.frame_count[t]);
    for (int i = d.frame_count[t]; i < padded; ++i) {
      d.observation_marker.push_back(0);
      d.observation_x.push_back(0.0);
      d.observation_y.push_back(0.0);
      d.observation_z.push_back(0.0);
    }
    d.max_per_frame = std::max(d.max_per_frame, padded);
  }
  return d;
}

// The loss and gradient loops in two stages per chunk of frames: first every observation's own terms
// (elementwise, vectorised across observations: on x86-64 also compiled for AVX2, chosen at run
// time; no FMA, so every lane rounds as the scalar code does), then the sums over observations in
// observation order, in the order the plain loop forms them: the results do not depend on the stage
// split or on the instruction set.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_ADDRESS__)
#define LEGTRACK_FIT_KERNEL __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define LEGTRACK_FIT_KERNEL
#endif

// One step's squared-gradient sums next = accum + g^2 and trial point x - lr g / next.
LEGTRACK_FIT_KERNEL
void AdaptiveStep(int n, double lr, const double* __restrict x, const double* __restrict g,
                  const double* __restrict accum, double* __restrict next_accum, double* __restrict trial) {
  for (int i = 0; i < n; ++i) {
    const double a = accum[i] + g[i] * g[i];
    next_accum[i] = a;
    trial[i] = x[i] - lr * (g[i] / a);
  }
}

// Directions (x, y, z apart, n of them) scaled to unit length where not 0, as Eigen's normalize().
LEGTRACK_FIT_KERNEL
void NormaliseDirections(int n, double* __restrict x, double* __restrict y, double* __restrict z) {
  for (int t = 0; t < n; ++t) {
    const double squared = (x[t] * x[t] + y[t] * y[t]) + z[t] * z[t];
    const double norm = squared > 0 ? std::sqrt(squared) : 1.0;  // x / 1 is x
    x[t] /= norm;
    y[t] /= norm;
    z[t] /= norm;
  }
}

// The gradients (gx, gy, gz) of n directions (x, y, z) less their parts along the directions:
// g - u (u.g) with u the unit direction (as Eigen's normalized()).
LEGTRACK_FIT_KERNEL
void ProjectOffDirections(int n, const double* __restrict x, const double* __restrict y, const double* __restrict z,
                          double* __restrict gx, double* __restrict gy, double* __restrict gz) {
  for (int t = 0; t < n; ++t) {
    const double squared = (x[t] * x[t] + y[t] * y[t]) + z[t] * z[t];
    const double norm = squared > 0 ? std::sqrt(squared) : 1.0;
    const double ux = x[t] / norm, uy = y[t] / norm, uz = z[t] / norm;
    const double along = (ux * gx[t] + uy * gy[t]) + uz * gz[t];
    gx[t] -= ux * along;
    gy[t] -= uy * along;
    gz[t] -= uz * along;
  }
}

// The radii of frame t's observations (its padded run): `all` (every marker's radius in slot
// order, padded) where the frame sees every marker, else gathered from `radius` into `gathered`.
inline const double* FrameRadii(const FitData& d, int t, const double* radius, const double* all, double* gathered) {
  const int begin = d.frame_begin[t], n = d.frame_count[t];
  if (n == static_cast<int>(d.markers.size())) return all;
  for (int i = 0; i < PaddedCount(n); ++i) gathered[i] = radius[d.observation_marker[begin + i]];
  return gathered;
}

// The N radii from `radius` into `all`, padded with zeros (FrameRadii).
inline void CopyRadii(int N, const double* radius, double* all, int size) {
  std::copy(radius, radius + N, all);
  std::fill(all + N, all + size, 0.0);
}

// The sphere's terms of frame t's n observations at centre c, radii r (per observation): with
// r = c - m and diff = r_j^2 - |r|^2, the term diff^2, radius gradient 4 diff r_j and centre
// gradient -4 diff r.
LEGTRACK_FIT_KERNEL
void SphereObservationTerms(int n, double cx, double cy, double cz, const double* __restrict mx,
                            const double* __restrict my, const double* __restrict mz, const double* __restrict radius,
                            double* __restrict term, double* __restrict radius_gradient, double* __restrict gx,
                            double* __restrict gy, double* __restrict gz) {
  for (int o = 0; o < n; ++o) {
    const double rj = radius[o];
    const double rx = cx - mx[o], ry = cy - my[o], rz = cz - mz[o];
    const double diff = rj * rj - ((rx * rx + ry * ry) + rz * rz);
    term[o] = diff * diff;
    radius_gradient[o] = 4 * diff * rj;
    const double w = -4 * diff;
    gx[o] = w * rx;
    gy[o] = w * ry;
    gz[o] = w * rz;
  }
}

// The cylinder's terms of frame t's n observations on the line (p, a), radii rp, ra (per
// observation): with r = p - m, along = r.a, perp = rp_j^2 - (|r|^2 - along^2),
// par = ra_j^2 - along^2: the term perp^2 + par^2, radius gradients 4 perp rp_j and 4 par ra_j,
// point gradient -4 perp (r - along a) - 4 par along a, direction gradient 4 (perp - par) along r.
LEGTRACK_FIT_KERNEL
void CylinderObservationTerms(int n, double p0, double p1, double p2, double a0, double a1, double a2,
                              const double* __restrict mx,
                              const double* __restrict my, const double* __restrict mz,
                              const double* __restrict perpendicular_radius, const double* __restrict parallel_radius,
                              double* __restrict term, double* __restrict perpendicular_gradient,
                              double* __restrict parallel_gradient, double* __restrict px, double* __restrict py,
                              double* __restrict pz, double* __restrict ax, double* __restrict ay, double* __restrict az) {
  for (int o = 0; o < n; ++o) {
    const double rp = perpendicular_radius[o], ra = parallel_radius[o];
    const double rx = p0 - mx[o], ry = p1 - my[o], rz = p2 - mz[o];
    const double along = (rx * a0 + ry * a1) + rz * a2;
    const double perp = rp * rp - (((rx * rx + ry * ry) + rz * rz) - along * along);
    const double par = ra * ra - along * along;
    term[o] = perp * perp + par * par;
    perpendicular_gradient[o] = 4 * perp * rp;
    parallel_gradient[o] = 4 * par * ra;
    // d(perp distance^2)/dr = 2 (r - along a), d(along^2)/dr = 2 along a; d/da: -2 along r, 2 along r.
    const double wp = -4 * perp, wa = 4 * par * along;
    px[o] = wp * (rx - along * a0) - wa * a0;
    py[o] = wp * (ry - along * a1) - wa * a1;
    pz[o] = wp * (rz - along * a2) - wa * a2;
    const double wd = 4 * (perp - par) * along;
    ax[o] = wd * rx;
    ay[o] = wd * ry;
    az[o] = wd * rz;
  }
}

// The sums of frame t's n observation terms, each in observation order: `loss` plus the terms
// (none when null) returned, the vector terms (x, y, z) added to gradient[0], gradient[stride] and
// gradient[2 stride].
inline double AddFrameTerms(int n, const double* __restrict term, const double* __restrict x, const double* __restrict y,
                            const double* __restrict z, double loss, double* __restrict gradient, int stride = 1) {
  double gx = gradient[0], gy = gradient[stride], gz = gradient[2 * stride];
  if (term != nullptr) {
    for (int i = 0; i < n; ++i) {
      loss += term[i];
      gx += x[i];
      gy += y[i];
      gz += z[i];
    }
  } else {
    for (int i = 0; i < n; ++i) {
      gx += x[i];
      gy += y[i];
      gz += z[i];
    }
  }
  gradient[0] = gx;
  gradient[stride] = gy;
  gradient[2 * stride] = gz;
  return loss;
}

// Frame t's per-observation radius gradients added to the radii's (gradient[slot]).
inline void AddRadiusGradients(const FitData& d, int t, const double* __restrict terms, double* __restrict gradient) {
  const int begin = d.frame_begin[t], n = d.frame_count[t];
  if (n == static_cast<int>(d.markers.size())) {
    for (int i = 0; i < n; ++i) gradient[i] += terms[i];
  } else {
    for (int i = 0; i < n; ++i) gradient[d.observation_marker[begin + i]] += terms[i];
  }
}

// Scratch for the observation terms of one frame.
struct FrameTerms {
  explicit FrameTerms(const FitData& d, int arrays)
      : size(std::max(d.max_per_frame, PaddedCount(static_cast<int>(d.markers.size())))), data(arrays * size) {}
  double* operator[](int i) { return data.data() + static_cast<size_t>(i) * size; }
  size_t size;
  std::vector<double> data;
};

// The sphere fit's loss at v = [radii (N), centres (3T)] (see the header), its gradient into g.
double SphereLossAndGradient(const FitData& d, double s, const Eigen::VectorXd& v, Eigen::VectorXd* gradient,
                             FrameTerms* scratch) {
  const int T = static_cast<int>(d.frames.size()), N = static_cast<int>(d.markers.size());
  const double* radius = v.data();
  double* g = gradient->data();
  gradient->setZero();
  using Map3 = Eigen::Map<Eigen::Vector3d>;
  using ConstMap3 = Eigen::Map<const Eigen::Vector3d>;
  double loss = 0.0;
  for (int t = 1; t < T; ++t) {
    if (!d.linked[t]) continue;
    const Eigen::Vector3d diff = ConstMap3(radius + N + 3 * t) - ConstMap3(radius + N + 3 * (t - 1));
    loss += s * diff.squaredNorm();
    const Eigen::Vector3d step = 2 * s * diff;
    Map3(g + N + 3 * t) += step;
    Map3(g + N + 3 * (t - 1)) -= step;
  }
  double *term = (*scratch)[0], *radius_gradient = (*scratch)[1], *gx = (*scratch)[2], *gy = (*scratch)[3],
         *gz = (*scratch)[4], *radii = (*scratch)[5], *all_radii = (*scratch)[6];
  CopyRadii(N, radius, all_radii, static_cast<int>(scratch->size));
  for (int t = 0; t < T; ++t) {
    const int begin = d.frame_begin[t], n = d.frame_count[t];
    const double* c = radius + N + 3 * t;
    SphereObservationTerms(PaddedCount(n), c[0], c[1], c[2], d.observation_x.data() + begin,
                           d.observation_y.data() + begin, d.observation_z.data() + begin,
                           FrameRadii(d, t, radius, all_radii, radii), term, radius_gradient, gx, gy, gz);
    loss = AddFrameTerms(n, term, gx, gy, gz, loss, g + N + 3 * t);
    AddRadiusGradients(d, t, radius_gradient, g);
  }
  return loss;
}

// The cylinder's lines in v = [perpendicular radii (N), parallel radii (N), points (3T), directions
// (3T)], coordinates apart (x of every frame, then y, then z): point t is (p[t], p[T + t],
// p[2T + t]) with p = v + 2N, direction t likewise with v + 2N + 3T.
struct Lines {
  const double* p;
  int T;
  Eigen::Vector3d point(int t) const { return Eigen::Vector3d(p[t], p[T + t], p[2 * T + t]); }
  Eigen::Vector3d axis(int t) const { return Eigen::Vector3d(p[3 * T + t], p[4 * T + t], p[5 * T + t]); }
};
// Adds `v` to the gradient of coordinates (first[t], first[T + t], first[2T + t]).
inline void AddAt(double* first, int T, int t, const Eigen::Vector3d& v) {
  first[t] += v(0);
  first[T + t] += v(1);
  first[2 * T + t] += v(2);
}

// The cylinder fit's loss at v (see Lines, and the header), its gradient into g, with the
// directions' parts perpendicular to the directions.
double CylinderLossAndGradient(const FitData& d, const std::vector<Eigen::Vector3d>& keep_centre, double k, double sa,
                               double sp, const Eigen::VectorXd& v, Eigen::VectorXd* gradient, FrameTerms* scratch) {
  const int T = static_cast<int>(d.frames.size()), N = static_cast<int>(d.markers.size()), L = 2 * N;
  const double* x = v.data();
  double* g = gradient->data();
  gradient->setZero();
  const Lines lines{x + L, T};
  double* const gp = g + L;          // point gradients
  double* const ga = g + L + 3 * T;  // direction gradients
  double loss = 0.0;
  for (int t = 0; t < T; ++t) {
    const Eigen::Vector3d p = lines.point(t), a = lines.axis(t);
    const Eigen::Vector3d kept = p - keep_centre[d.frames[t]];
    loss += k * kept.squaredNorm();
    AddAt(gp, T, t, 2 * k * kept);
    if (d.linked[t]) {
      const Eigen::Vector3d dp = p - lines.point(t - 1);
      const Eigen::Vector3d da = a - lines.axis(t - 1);
      loss += sp * dp.squaredNorm();
      loss += sa * da.squaredNorm();
      const Eigen::Vector3d step_p = 2 * sp * dp, step_a = 2 * sa * da;
      AddAt(gp, T, t, step_p);
      AddAt(gp, T, t - 1, -step_p);
      AddAt(ga, T, t, step_a);
      AddAt(ga, T, t - 1, -step_a);
    }
  }
  double *term = (*scratch)[0], *perpendicular_gradient = (*scratch)[1], *parallel_gradient = (*scratch)[2],
         *px = (*scratch)[3], *py = (*scratch)[4], *pz = (*scratch)[5], *ax = (*scratch)[6], *ay = (*scratch)[7],
         *az = (*scratch)[8], *perpendicular_radii = (*scratch)[9], *parallel_radii = (*scratch)[10],
         *all_perpendicular = (*scratch)[11], *all_parallel = (*scratch)[12];
  CopyRadii(N, x, all_perpendicular, static_cast<int>(scratch->size));
  CopyRadii(N, x + N, all_parallel, static_cast<int>(scratch->size));
  for (int t = 0; t < T; ++t) {
    const int begin = d.frame_begin[t], n = d.frame_count[t];
    const double* p = x + L;
    CylinderObservationTerms(PaddedCount(n), p[t], p[T + t], p[2 * T + t], p[3 * T + t], p[4 * T + t], p[5 * T + t],
                             d.observation_x.data() + begin, d.observation_y.data() + begin,
                             d.observation_z.data() + begin, FrameRadii(d, t, x, all_perpendicular, perpendicular_radii),
                             FrameRadii(d, t, x + N, all_parallel, parallel_radii), term, perpendicular_gradient,
                             parallel_gradient, px, py, pz, ax, ay, az);
    loss = AddFrameTerms(n, term, px, py, pz, loss, gp + t, T);
    loss = AddFrameTerms(n, nullptr, ax, ay, az, loss, ga + t, T);
    AddRadiusGradients(d, t, perpendicular_gradient, g);
    AddRadiusGradients(d, t, parallel_gradient, g + N);
  }
  // The directions stay unit: only their gradient perpendicular to them moves them.
  const double* a = x + L + 3 * T;
  ProjectOffDirections(T, a, a + T, a + 2 * T, ga, ga + T, ga + 2 * T);
  return loss;
}

// AddBiomechanics' per-coordinate adaptive gradient descent (see the header). `loss_and_gradient(v,
// g)` returns the loss at v and writes its gradient to g (sized as v). `accumulate_always`: the
// squared gradients are summed on every step (cylinder), else on accepted steps only (sphere).
// `normalise(v)` is applied to every trial point (the cylinder's unit directions). Each step costs
// one evaluation of loss and gradient together (the gradient of a rejected trial goes unused) and no
// allocation. Returns the loss; `initial_loss` gets the loss at the start.
template <typename LossAndGradient, typename Normalise>
double AdaptiveGradientDescent(Eigen::VectorXd* x, const LossAndGradient& loss_and_gradient, const Normalise& normalise,
                               double accum_start, bool accumulate_always, int iterations, double* initial_loss) {
  const Eigen::Index n = x->size();
  double lr = 1.0;
  Eigen::VectorXd accum = Eigen::VectorXd::Constant(n, accum_start);
  Eigen::VectorXd next_accum(n), trial(n), g(n), trial_g(n);
  double loss = loss_and_gradient(*x, &g);
  *initial_loss = loss;
  for (int i = 0; i < iterations; ++i) {
    AdaptiveStep(static_cast<int>(n), lr, x->data(), g.data(), accum.data(), next_accum.data(), trial.data());
    if (accumulate_always) accum.swap(next_accum);
    normalise(&trial);
    const double trial_loss = loss_and_gradient(trial, &trial_g);
    if (trial_loss < loss) {
      x->swap(trial);
      g.swap(trial_g);
      loss = trial_loss;
      if (!accumulate_always) accum.swap(next_accum);
      lr *= 1.1;
    } else {
      lr *= 0.5;
    }
  }
  return loss;
}

}  // namespace

SphereFit FitJointCentreSphere(const MarkerRecording& recording, const std::vector<int>& markers,
                               const std::vector<Eigen::Vector3d>& initial_centre, const SphereCylinderFitOptions& options) {
  options.Validate();
  LEGTRACK_CHECK(static_cast<int>(initial_centre.size()) == recording.NumFrames()) << "initial_centre per frame";
  std::vector<bool> use(recording.NumFrames());
  for (int f = 0; f < recording.NumFrames(); ++f) use[f] = initial_centre[f].allFinite();
  const FitData d = GatherFitData(recording, markers, use, 3, "sphere-fit joint centre");
  const int T = static_cast<int>(d.frames.size()), N = static_cast<int>(d.markers.size());
  // x = [radii (N), centres (3T)].
  Eigen::VectorXd x = Eigen::VectorXd::Zero(N + 3 * T);
  std::vector<int> count(N, 0);
  for (int t = 0; t < T; ++t) {
    x.segment<3>(N + 3 * t) = initial_centre[d.frames[t]];
    for (int j = 0; j < N; ++j) {
      if (!d.observed[t][j]) continue;
      x(j) += (initial_centre[d.frames[t]] - d.position[t][j]).norm();
      ++count[j];
    }
  }
  for (int j = 0; j < N; ++j) x(j) /= std::max(1, count[j]);
  const double s = options.sphere_smoothing;
  FrameTerms scratch(d, 7);
  auto loss_and_gradient = [&](const Eigen::VectorXd& v, Eigen::VectorXd* g) {
    return SphereLossAndGradient(d, s, v, g, &scratch);
  };
  SphereFit out;
  out.num_frames = T;
  double initial_loss = 0.0;
  out.loss = AdaptiveGradientDescent(&x, loss_and_gradient, [](Eigen::VectorXd*) {}, 1.0, false, options.iterations,
                                     &initial_loss) /
             std::max(1, T);
  out.initial_loss = initial_loss / std::max(1, T);
  out.centre_in_world.assign(recording.NumFrames(), kNaN3);
  for (int t = 0; t < T; ++t) out.centre_in_world[d.frames[t]] = x.segment<3>(N + 3 * t);
  out.radii.assign(markers.size(), std::numeric_limits<double>::quiet_NaN());
  for (size_t i = 0; i < markers.size(); ++i) {
    if (d.marker_slot[i] >= 0) out.radii[i] = x(d.marker_slot[i]);
  }
  return out;
}

CylinderFit FitJointAxisCylinder(const MarkerRecording& recording, const std::vector<int>& markers,
                                 const std::vector<Eigen::Vector3d>& initial_point,
                                 const std::vector<Eigen::Vector3d>& initial_axis,
                                 const std::vector<Eigen::Vector3d>& keep_centre, const SphereCylinderFitOptions& options) {
  options.Validate();
  const int F = recording.NumFrames();
  LEGTRACK_CHECK(static_cast<int>(initial_point.size()) == F && static_cast<int>(initial_axis.size()) == F &&
                 static_cast<int>(keep_centre.size()) == F)
      << "cylinder fit inputs per frame";
  std::vector<bool> use(F);
  for (int f = 0; f < F; ++f) {
    use[f] = initial_point[f].allFinite() && initial_axis[f].allFinite() && initial_axis[f].norm() > 0 && keep_centre[f].allFinite();
  }
  const FitData d = GatherFitData(recording, markers, use, 2, "cylinder-fit joint axis");
  const int T = static_cast<int>(d.frames.size()), N = static_cast<int>(d.markers.size());
  // x = [perpendicular radii (N), parallel radii (N), points (3T), unit directions (3T)] (Lines).
  const int L = 2 * N;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(L + 6 * T);
  std::vector<int> count(N, 0);
  Eigen::Vector3d previous_axis = Eigen::Vector3d::Zero();
  for (int t = 0; t < T; ++t) {
    const Eigen::Vector3d p = initial_point[d.frames[t]];
    Eigen::Vector3d a = initial_axis[d.frames[t]].normalized();
    // A line's direction has no sign: keep each frame's nearer the one before.
    if (t > 0 && a.dot(previous_axis) < 0) a = -a;
    previous_axis = a;
    for (int c = 0; c < 3; ++c) {
      x(L + c * T + t) = p(c);
      x(L + (3 + c) * T + t) = a(c);
    }
    for (int j = 0; j < N; ++j) {
      if (!d.observed[t][j]) continue;
      const Eigen::Vector3d r = p - d.position[t][j];
      const double along = r.dot(a);
      x(j) += (r - along * a).norm();
      x(N + j) += std::abs(along);
      ++count[j];
    }
  }
  for (int j = 0; j < N; ++j) {
    x(j) /= std::max(1, count[j]);
    x(N + j) /= std::max(1, count[j]);
  }
  const double k = options.cylinder_keep_centre, sa = options.cylinder_axis_smoothing, sp = options.cylinder_point_smoothing;
  FrameTerms scratch(d, 13);
  auto loss_and_gradient = [&](const Eigen::VectorXd& v, Eigen::VectorXd* g) {
    return CylinderLossAndGradient(d, keep_centre, k, sa, sp, v, g, &scratch);
  };
  auto normalise = [&](Eigen::VectorXd* v) {
    double* a = v->data() + L + 3 * T;
    NormaliseDirections(T, a, a + T, a + 2 * T);
  };
  CylinderFit out;
  out.num_frames = T;
  double initial_loss = 0.0;
  out.loss = AdaptiveGradientDescent(&x, loss_and_gradient, normalise, 0.001, true, options.iterations, &initial_loss) /
             std::max(1, T);
  out.initial_loss = initial_loss / std::max(1, T);
  out.point_in_world.assign(F, kNaN3);
  out.axis_in_world.assign(F, kNaN3);
  const Lines lines{x.data() + L, T};
  for (int t = 0; t < T; ++t) {
    out.point_in_world[d.frames[t]] = lines.point(t);
    out.axis_in_world[d.frames[t]] = lines.axis(t);
  }
  out.perpendicular_radii.assign(markers.size(), std::numeric_limits<double>::quiet_NaN());
  out.parallel_radii = out.perpendicular_radii;
  for (size_t i = 0; i < markers.size(); ++i) {
    if (d.marker_slot[i] < 0) continue;
    out.perpendicular_radii[i] = x(d.marker_slot[i]);
    out.parallel_radii[i] = x(N + d.marker_slot[i]);
  }
  return out;
}

double JointMarkerVariability(const MarkerRecording& recording, const std::vector<int>& markers) {
  double sum = 0.0;
  for (size_t i = 0; i < markers.size(); ++i) {
    for (size_t j = i + 1; j < markers.size(); ++j) {
      std::vector<double> dist;
      for (int f = 0; f < recording.NumFrames(); ++f) {
        if (recording.IsValid(f, markers[i]) && recording.IsValid(f, markers[j])) {
          dist.push_back((recording.Position(f, markers[i]) - recording.Position(f, markers[j])).norm());
        }
      }
      if (dist.empty()) continue;
      double mean = 0.0;
      for (double v : dist) mean += v;
      mean /= static_cast<double>(dist.size());
      double squares = 0.0;
      for (double v : dist) squares += (v - mean) * (v - mean);
      if (mean > 0) sum += std::sqrt(squares) / mean;
    }
  }
  return sum;
}

JointFitWeights JointFitWeightsFromLosses(double sphere_loss, double cylinder_loss, double variability,
                                          const SphereCylinderFitOptions& options) {
  options.Validate();
  JointFitWeights w;
  auto ratio = [](double score, double loss) { return loss > 0 ? score / loss : std::numeric_limits<double>::infinity(); };
  if (!(variability >= options.min_variability)) {
    w.sphere = std::min(0.1, 0.1 * ratio(options.sphere_score, sphere_loss));
    return w;
  }
  if (cylinder_loss < 5 * sphere_loss) {
    w.cylinder = std::min(options.max_cylinder_weight, ratio(options.cylinder_score, cylinder_loss));
  } else {
    w.sphere = std::min(options.max_sphere_weight, ratio(options.sphere_score, sphere_loss));
  }
  return w;
}

void VisitFields(SphereCylinderFitOptions& o, OptionVisitor& v) {
  v.Field({"iterations", "Adaptive gradient steps per fit"}, &o.iterations);
  v.Field({"sphere_smoothing", "Sphere fit: smoothing of the centre over frames (s_c)"}, &o.sphere_smoothing);
  v.Field({"cylinder_keep_centre", "Cylinder fit: pull towards the sphere fit's centre (k)"}, &o.cylinder_keep_centre);
  v.Field({"cylinder_axis_smoothing", "Cylinder fit: smoothing of the axis over frames (s_a)"},
          &o.cylinder_axis_smoothing);
  v.Field({"cylinder_point_smoothing", "Cylinder fit: smoothing of the axis point over frames (s_p)"},
          &o.cylinder_point_smoothing);
  v.Field({"sphere_score", "Loss scale of a sphere fit's weight"}, &o.sphere_score);
  v.Field({"cylinder_score", "Loss scale of a cylinder fit's weight"}, &o.cylinder_score);
  v.Field({"max_sphere_weight", "Largest weight of a joint centre term"}, &o.max_sphere_weight);
  v.Field({"max_cylinder_weight", "Largest weight of a joint axis term"}, &o.max_cylinder_weight);
  v.Field({"min_variability", "Smallest marker motion variability for a fit to be used"}, &o.min_variability);
}

}  // namespace legtrack
