#include "capture/joint_fit.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <sstream>

#include "core/csv.h"
#include "core/error.h"

namespace legtrack {

void SphereCylinderFitOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& rule) { ThrowInputError("joint_fit." + field, rule); };
  if (iterations < 1) fail("iterations", "must be >= 1, got " + std::to_string(iterations));
  for (const auto& [name, v] : {std::pair<const char*, double>{"sphere_smoothing", sphere_smoothing},
                                {"cylinder_keep_centre", cylinder_keep_centre},
                                {"cylinder_axis_smoothing", cylinder_axis_smoothing},
                                {"cylinder_point_smoothing", cylinder_point_smoothing},
                                {"min_variability", min_variability}}) {
    if (!(v >= 0.0) || !std::isfinite(v)) fail(name, "must be a finite number >= 0, got " + FormatDouble(v));
  }
  for (const auto& [name, v] : {std::pair<const char*, double>{"sphere_score", sphere_score},
                                {"cylinder_score", cylinder_score},
                                {"max_sphere_weight", max_sphere_weight},
                                {"max_cylinder_weight", max_cylinder_weight}}) {
    if (!(v > 0.0) || !std::isfinite(v)) fail(name, "must be a finite number > 0, got " + FormatDouble(v));
  }
}

std::string SphereFit::BriefReport() const {
  std::ostringstream s;
  s.precision(3);
  s << "sphere fit over " << num_frames << " frames: loss per frame " << initial_loss << " -> " << loss << " m^4";
  return s.str();
}

std::string CylinderFit::BriefReport() const {
  std::ostringstream s;
  s.precision(3);
  s << "cylinder fit over " << num_frames << " frames: loss per frame " << initial_loss << " -> " << loss << " m^4";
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
  // The observed (t, j) pairs in frame order, for the loss and gradient loops: frame t's are
  // [frame_begin[t], frame_begin[t + 1]), each a marker slot and its position.
  std::vector<int> frame_begin;
  std::vector<int> observation_marker;
  std::vector<Eigen::Vector3d> observation_position;
};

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
    ThrowInputError(recording.source().string(), "the " + what + " needs " + std::to_string(min_markers) +
                                                     " markers observed in the frames used, got " +
                                                     std::to_string(d.markers.size()));
  }
  const int T = static_cast<int>(d.frames.size());
  d.position.assign(T, std::vector<Eigen::Vector3d>(d.markers.size(), Eigen::Vector3d::Zero()));
  d.observed.assign(T, std::vector<bool>(d.markers.size(), false));
  d.frame_begin.assign(1, 0);
  for (int t = 0; t < T; ++t) {
    for (size_t j = 0; j < d.markers.size(); ++j) {
      if (!recording.IsValid(d.frames[t], d.markers[j])) continue;
      d.position[t][j] = recording.Position(d.frames[t], d.markers[j]);
      d.observed[t][j] = true;
      d.observation_marker.push_back(static_cast<int>(j));
      d.observation_position.push_back(d.position[t][j]);
    }
    d.frame_begin.push_back(static_cast<int>(d.observation_marker.size()));
  }
  return d;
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
    next_accum = accum + g.cwiseProduct(g);
    if (accumulate_always) accum = next_accum;
    trial = *x - lr * g.cwiseQuotient(next_accum);
    normalise(&trial);
    const double trial_loss = loss_and_gradient(trial, &trial_g);
    if (trial_loss < loss) {
      x->swap(trial);
      g.swap(trial_g);
      loss = trial_loss;
      accum.swap(next_accum);
      lr *= 1.1;
    } else {
      lr *= 0.5;
    }
  }
  return loss;
}

// The sphere fit's loss at v = [radii (N), centres (3T)] (see the header), its gradient into g.
double SphereLossAndGradient(const FitData& d, double s, const Eigen::VectorXd& v, Eigen::VectorXd* gradient) {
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
  const int* marker = d.observation_marker.data();
  const Eigen::Vector3d* position = d.observation_position.data();
  for (int t = 0; t < T; ++t) {
    const Eigen::Vector3d c = ConstMap3(radius + N + 3 * t);
    Eigen::Vector3d gc = Map3(g + N + 3 * t);
    for (int o = d.frame_begin[t]; o < d.frame_begin[t + 1]; ++o) {
      const int j = marker[o];
      const double rj = radius[j];
      const Eigen::Vector3d r = c - position[o];
      const double diff = rj * rj - r.squaredNorm();
      loss += diff * diff;
      g[j] += 4 * diff * rj;
      gc += -4 * diff * r;
    }
    Map3(g + N + 3 * t) = gc;
  }
  return loss;
}

// The cylinder fit's loss at v = [perpendicular radii (N), parallel radii (N), lines (6T)] (see the
// header), its gradient into g, with the directions' parts perpendicular to the directions.
double CylinderLossAndGradient(const FitData& d, const std::vector<Eigen::Vector3d>& keep_centre, double k, double sa,
                               double sp, const Eigen::VectorXd& v, Eigen::VectorXd* gradient) {
  const int T = static_cast<int>(d.frames.size()), N = static_cast<int>(d.markers.size()), L = 2 * N;
  const double* x = v.data();
  double* g = gradient->data();
  gradient->setZero();
  using Map3 = Eigen::Map<Eigen::Vector3d>;
  using ConstMap3 = Eigen::Map<const Eigen::Vector3d>;
  double loss = 0.0;
  for (int t = 0; t < T; ++t) {
    const ConstMap3 p(x + L + 6 * t), a(x + L + 6 * t + 3);
    const Eigen::Vector3d kept = p - keep_centre[d.frames[t]];
    loss += k * kept.squaredNorm();
    Map3(g + L + 6 * t) += 2 * k * kept;
    if (d.linked[t]) {
      const Eigen::Vector3d dp = p - ConstMap3(x + L + 6 * (t - 1));
      const Eigen::Vector3d da = a - ConstMap3(x + L + 6 * (t - 1) + 3);
      loss += sp * dp.squaredNorm();
      loss += sa * da.squaredNorm();
      const Eigen::Vector3d gp = 2 * sp * dp, ga = 2 * sa * da;
      Map3(g + L + 6 * t) += gp;
      Map3(g + L + 6 * (t - 1)) -= gp;
      Map3(g + L + 6 * t + 3) += ga;
      Map3(g + L + 6 * (t - 1) + 3) -= ga;
    }
  }
  const int* marker = d.observation_marker.data();
  const Eigen::Vector3d* position = d.observation_position.data();
  for (int t = 0; t < T; ++t) {
    const Eigen::Vector3d p = ConstMap3(x + L + 6 * t), a = ConstMap3(x + L + 6 * t + 3);
    Eigen::Vector3d gp = Map3(g + L + 6 * t), ga = Map3(g + L + 6 * t + 3);
    for (int o = d.frame_begin[t]; o < d.frame_begin[t + 1]; ++o) {
      const int j = marker[o];
      const double rp = x[j], ra = x[N + j];
      const Eigen::Vector3d r = p - position[o];
      const double along = r.dot(a);
      const double perp = rp * rp - (r.squaredNorm() - along * along);
      const double par = ra * ra - along * along;
      loss += perp * perp + par * par;
      g[j] += 4 * perp * rp;
      g[N + j] += 4 * par * ra;
      // d(perp distance^2)/dr = 2 (r - along a), d(along^2)/dr = 2 along a; d/da: -2 along r, 2 along r.
      gp += -4 * perp * (r - along * a) - 4 * par * along * a;
      ga += 4 * (perp - par) * along * r;
    }
    // The directions stay unit: only their gradient perpendicular to them moves them.
    const Eigen::Vector3d unit = a.normalized();
    ga -= unit * unit.dot(ga);
    Map3(g + L + 6 * t) = gp;
    Map3(g + L + 6 * t + 3) = ga;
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
  auto loss_and_gradient = [&](const Eigen::VectorXd& v, Eigen::VectorXd* g) { return SphereLossAndGradient(d, s, v, g); };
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
  // x = [perpendicular radii (N), parallel radii (N), lines (6T: point, unit direction)].
  const int L = 2 * N;
  Eigen::VectorXd x = Eigen::VectorXd::Zero(L + 6 * T);
  std::vector<int> count(N, 0);
  for (int t = 0; t < T; ++t) {
    const Eigen::Vector3d p = initial_point[d.frames[t]];
    Eigen::Vector3d a = initial_axis[d.frames[t]].normalized();
    // A line's direction has no sign: keep each frame's nearer the one before.
    if (t > 0 && a.dot(x.segment<3>(L + 6 * (t - 1) + 3)) < 0) a = -a;
    x.segment<3>(L + 6 * t) = p;
    x.segment<3>(L + 6 * t + 3) = a;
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
  auto loss_and_gradient = [&](const Eigen::VectorXd& v, Eigen::VectorXd* g) {
    return CylinderLossAndGradient(d, keep_centre, k, sa, sp, v, g);
  };
  auto normalise = [&](Eigen::VectorXd* v) {
    for (int t = 0; t < T; ++t) v->segment<3>(L + 6 * t + 3).normalize();
  };
  CylinderFit out;
  out.num_frames = T;
  double initial_loss = 0.0;
  out.loss = AdaptiveGradientDescent(&x, loss_and_gradient, normalise, 0.001, true, options.iterations, &initial_loss) /
             std::max(1, T);
  out.initial_loss = initial_loss / std::max(1, T);
  out.point_in_world.assign(F, kNaN3);
  out.axis_in_world.assign(F, kNaN3);
  for (int t = 0; t < T; ++t) {
    out.point_in_world[d.frames[t]] = x.segment<3>(L + 6 * t);
    out.axis_in_world[d.frames[t]] = x.segment<3>(L + 6 * t + 3);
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

}  // namespace legtrack
