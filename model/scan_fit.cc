// The scan fit's schedule (model/scan_fit.h): start alignment, heading candidates, coarse to fine
// stages, the refusals and the summary.
#include "model/scan_fit.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/parallel.h"
#include "core/text.h"
#include "model/kinematics.h"
#include "model/scan_fit_internal.h"
#include "model/shaped_model.h"

namespace legtrack {

using internal::FitStage;
using internal::FitState;
using internal::MatchCounts;
using internal::PreparedScan;
using internal::SurfaceMatch;
using internal::SurfaceMatcher;

namespace {

constexpr EnumName<ScanUnits> kScanUnitsNames[] = {
    {ScanUnits::kMetre, "m"},
    {ScanUnits::kCentimetre, "cm"},
    {ScanUnits::kMillimetre, "mm"},
};
constexpr EnumName<ScanUpAxis> kScanUpAxisNames[] = {
    {ScanUpAxis::kZ, "z"},
    {ScanUpAxis::kY, "y"},
    {ScanUpAxis::kX, "x"},
};

// The outlier gate grows by these factors in the rigid and the joint stages (the start is coarse).
constexpr double kRigidGateFactor = 4.0;
constexpr double kPoseGateFactor = 2.0;
// A stage stops when its cost per point changes by less than this, relative.
constexpr double kStageTolerance = 1e-4;
// A segment with fewer matched points than this is reported (its shape rests on the priors).
constexpr int kFewSegmentPoints = 20;

// Every step-th of `ids`, about `count` of them (all when count <= 0 or count >= size).
std::vector<int> Strided(const std::vector<int>& ids, int count) {
  if (count <= 0 || count >= static_cast<int>(ids.size())) return ids;
  std::vector<int> out;
  out.reserve(count);
  const double step = static_cast<double>(ids.size()) / count;
  for (int i = 0; i < count; ++i) out.push_back(ids[static_cast<size_t>(i * step)]);
  return out;
}

// Runs rounds of closest points and solves.
class FitRunner {
 public:
  FitRunner(const LegModel& model, const PreparedScan& scan, const ScanFitOptions& options, int threads)
      : model_(model), scan_(scan), options_(options), threads_(threads), matcher_(model), state_(model),
        cos_max_(std::cos(options.normal_max_angle * M_PI / 180.0)) {}

  // Matches `ids` at the fit's parameters; returns the robust cost per point, far and unmatched
  // points counted at the gate.
  double Score(const FitState& fit, const std::vector<int>& ids, double gate, std::vector<SurfaceMatch>* matches,
               MatchCounts* counts) {
    UpdateKinematics(model_, fit.pose, fit.shape, &state_);
    matcher_.Update(state_);
    *counts = matcher_.Match(scan_, ids, gate, cos_max_ < 1e-12 ? 0.0 : cos_max_, threads_, matches);
    double sum = (counts->far + counts->unmatched) * internal::HuberRho(gate, options_.huber_scale);
    for (const auto& m : *matches) sum += internal::HuberRho(m.distance, options_.huber_scale);
    return sum / std::max<size_t>(1, ids.size());
  }

  // Up to `rounds` rounds of a stage; returns the last score.
  double Stage(FitState* fit, const std::vector<int>& ids, FitStage stage, double gate, int rounds) {
    std::vector<SurfaceMatch> matches;
    MatchCounts counts;
    double last = std::numeric_limits<double>::infinity();
    for (int r = 0; r < rounds; ++r) {
      const double score = Score(*fit, ids, gate, &matches, &counts);
      if (matches.size() < 10) return score;
      if (std::abs(last - score) < kStageTolerance * last) return score;
      last = score;
      const internal::RoundOutcome outcome =
          internal::SolveRound(model_, scan_, matches, stage, options_, threads_, fit);
      ++rounds_;
      iterations_ += outcome.iterations;
    }
    return Score(*fit, ids, gate, &matches, &counts);
  }

  int rounds() const { return rounds_; }
  int iterations() const { return iterations_; }

 private:
  const LegModel& model_;
  const PreparedScan& scan_;
  const ScanFitOptions& options_;
  int threads_;
  SurfaceMatcher matcher_;
  LegState state_;
  double cos_max_;
  int rounds_ = 0;
  int iterations_ = 0;
};

// Area-weighted centroid and lowest point of the model at zero pose, identity root, `shape`.
void ModelFootprint(const LegModel& model, const Eigen::VectorXd& shape, Eigen::Vector3d* centroid, double* min_z) {
  LegState state(model);
  UpdateKinematics(model, PoseParameters::Zero(), shape, &state);
  PoseVertices(model, &state);
  const auto& v = state.vertices_in_world();
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double area = 0.0;
  for (const auto& t : model.triangles()) {
    const double a = 0.5 * (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]).norm();
    sum += a * (v[t[0]] + v[t[1]] + v[t[2]]) / 3.0;
    area += a;
  }
  *centroid = area > 0.0 ? Eigen::Vector3d(sum / area) : Eigen::Vector3d::Zero();
  *min_z = std::numeric_limits<double>::infinity();
  for (const auto& p : v) *min_z = std::min(*min_z, p.z());
}

// The scan's kept points: centroid, robust lowest and highest z, principal horizontal direction.
struct ScanFrame {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  double low = 0.0, high = 0.0;
  double principal_angle = 0.0;
};

ScanFrame FrameOf(const PreparedScan& scan) {
  ScanFrame f;
  std::vector<double> z;
  z.reserve(scan.kept.size());
  for (int i : scan.kept) {
    f.centroid += scan.points[i];
    z.push_back(scan.points[i].z());
  }
  f.centroid /= static_cast<double>(scan.kept.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int i : scan.kept) {
    const Eigen::Vector2d d = (scan.points[i] - f.centroid).head<2>();
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(cov);
  const Eigen::Vector2d axis = eigen.eigenvectors().col(1);
  f.principal_angle = std::atan2(axis.y(), axis.x());
  const size_t k = static_cast<size_t>(0.001 * (z.size() - 1));
  std::nth_element(z.begin(), z.begin() + k, z.end());
  f.low = z[k];
  std::nth_element(z.begin(), z.begin() + (z.size() - 1 - k), z.end());
  f.high = z[z.size() - 1 - k];
  return f;
}

// The standing pose at `heading` with the shape scaled by `scale`, placed on the scan.
FitState StartState(const LegModel& model, const ScanFrame& frame, double scale, double heading) {
  FitState fit;
  fit.shape = scale * model.reference_shape();
  fit.start_shape = fit.shape;
  Eigen::Vector3d centroid;
  double min_z = 0.0;
  ModelFootprint(model, fit.shape, &centroid, &min_z);
  const Eigen::Matrix3d R = ExpSO3(Eigen::Vector3d(0.0, 0.0, heading));
  const Eigen::Vector3d rotated = R * centroid;
  fit.pose.setZero();
  fit.pose.head<3>() << frame.centroid.x() - rotated.x(), frame.centroid.y() - rotated.y(), frame.low - min_z;
  fit.pose.segment<3>(3) << 0.0, 0.0, heading;
  return fit;
}

// The side of a segment by its name's suffix: 0 right, 1 left, -1 neither.
int SideOf(const std::string& name) {
  if (name.size() < 2) return -1;
  const std::string tail = name.substr(name.size() - 2);
  return tail == "_r" ? 0 : tail == "_l" ? 1 : -1;
}

// Per-segment residuals, the summary's statistics and the picture's per-point distances.
void Finish(const LegModel& model, const PreparedScan& scan, const std::vector<SurfaceMatch>& matches,
            ScanFitResult* result) {
  ScanFitSummary& s = result->summary;
  std::vector<int> count(model.num_segments(), 0);
  std::vector<double> sum(model.num_segments(), 0.0), max(model.num_segments(), 0.0);
  std::vector<double> distances;
  distances.reserve(matches.size());
  result->points = scan.points;
  result->residuals.assign(scan.points.size(), std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < scan.points.size(); ++i) {
    if (scan.floor[i]) result->residuals[i] = std::numeric_limits<double>::quiet_NaN();
  }
  for (const auto& m : matches) {
    ++count[m.segment];
    sum[m.segment] += m.distance;
    max[m.segment] = std::max(max[m.segment], m.distance);
    distances.push_back(m.distance);
    result->residuals[m.scan_index] = m.distance;
  }
  std::vector<bool> has_surface(model.num_segments(), false);
  for (const auto& t : model.triangles()) has_surface[t.segment] = true;
  for (int k = 0; k < model.num_segments(); ++k) {
    if (!has_surface[k]) continue;
    s.segments.push_back({model.segment_name(k), count[k], count[k] ? sum[k] / count[k] : 0.0, max[k]});
    if (count[k] < kFewSegmentPoints) {
      s.warnings.push_back(model.segment_name(k) + ": " + CountOf(count[k], "matched scan point") +
                           ": its shape rests on the priors");
    }
  }
  if (!distances.empty()) {
    s.mean_residual = std::accumulate(distances.begin(), distances.end(), 0.0) / distances.size();
    s.max_residual = *std::max_element(distances.begin(), distances.end());
    std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
    s.median_residual = distances[distances.size() / 2];
  }
}

void CheckLegCoverage(const LegModel& model, const std::vector<SurfaceMatch>& matches, const ScanCloud& scan,
                      const ScanFitOptions& options) {
  std::vector<int> count(model.num_segments(), 0);
  for (const auto& m : matches) ++count[m.segment];
  for (int side = 0; side < 2; ++side) {
    int total = 0;
    std::vector<std::string> parts;
    for (int k = 0; k < model.num_segments(); ++k) {
      if (SideOf(model.segment_name(k)) != side || count[k] == 0) continue;
      total += count[k];
      parts.push_back(model.segment_name(k) + " " + std::to_string(count[k]));
    }
    if (total >= options.min_leg_points) continue;
    ThrowInputError(scan.source,
                    std::string("the scan covers the ") + (side == 0 ? "right" : "left") + " leg with " +
                        CountOf(total, "matched point") + (parts.empty() ? "" : " (" + Join(parts) + ")") +
                        "; at least " + std::to_string(options.min_leg_points) + " are needed (min_leg_points)",
                    "Scan both legs from the waist down (a scan of one leg cannot give the other's shape)");
  }
}

void AddWarnings(const LegModel& model, const ScanFitResult& result, const ScanFitOptions& options,
                 ScanFitSummary* s) {
  const int kept = s->scan_points - s->floor_points;
  if (s->outlier_points > 0.2 * kept) {
    s->warnings.push_back(CountOf(s->outlier_points, "point") + " of " + std::to_string(kept) + " lie farther than " +
                          FormatFixed(options.outlier_gate, 3) + " m from the fitted model (clothing or objects?)");
  }
  for (int i = 0; i < model.num_shape_parameters(); ++i) {
    const double f = result.shape[i] / model.reference_shape()[i];
    if (f < 0.501 || f > 1.999) {
      s->warnings.push_back(model.shape_parameter_names()[i] + " reached its bound (" + FormatFixed(f, 2) +
                            " x the model's)");
    }
  }
}

// Heading candidates: rigid rounds from each, the lowest robust cost wins (heading and cost into
// the summary).
FitState ChooseStart(const LegModel& model, const ScanFrame& frame, double scale, const std::vector<int>& coarse,
                     const ScanFitOptions& options, FitRunner* runner, ScanFitSummary* s) {
  FitState best;
  double best_score = std::numeric_limits<double>::infinity();
  const double rigid_gate = kRigidGateFactor * options.outlier_gate;
  for (int h = 0; h < options.heading_candidates; ++h) {
    const double heading = frame.principal_angle - M_PI / 2 + 2.0 * M_PI * h / options.heading_candidates;
    FitState fit = StartState(model, frame, scale, heading);
    const double score = runner->Stage(&fit, coarse, FitStage::kRigid, rigid_gate, options.rigid_rounds);
    if (score < best_score) {
      best_score = score;
      best = fit;
      s->heading = std::remainder(heading, 2.0 * M_PI);
    }
  }
  s->start_cost = best_score;
  return best;
}

// The refusal of a scan that is not near the model after the start alignment.
void CheckNearModel(const FitState& start, const std::vector<int>& coarse, const ScanCloud& scan,
                    const ScanFitOptions& options, FitRunner* runner) {
  std::vector<SurfaceMatch> matches;
  MatchCounts counts;
  runner->Score(start, coarse, options.outlier_gate, &matches, &counts);
  const double near = static_cast<double>(matches.size() + counts.unmatched) / coarse.size();
  if (near >= options.min_near_fraction) return;
  ThrowInputError(scan.source,
                  "after the start alignment only " + FormatFixed(100.0 * near, 1) + "% of the scan's points lie within " +
                      FormatFixed(options.outlier_gate, 3) + " m of the model; at least " +
                      FormatFixed(100.0 * options.min_near_fraction, 0) + "% are needed (min_near_fraction)",
                  "Check that the scan shows the subject standing (legs apart, feet on the floor) in the units and "
                  "axes declared (scan_units, scan_up_axis), and that the model is a lower-body model");
}

}  // namespace

std::string ScanUnitsToString(ScanUnits value) { return EnumToName(kScanUnitsNames, value); }
ScanUnits StringToScanUnits(const std::string& value, const std::string& where) {
  return EnumFromName(kScanUnitsNames, value, where, "scan unit");
}
double MetresPerUnit(ScanUnits value) {
  return value == ScanUnits::kMetre ? 1.0 : value == ScanUnits::kCentimetre ? 0.01 : 0.001;
}
std::string ScanUpAxisToString(ScanUpAxis value) { return EnumToName(kScanUpAxisNames, value); }
ScanUpAxis StringToScanUpAxis(const std::string& value, const std::string& where) {
  return EnumFromName(kScanUpAxisNames, value, where, "scan up axis");
}

Eigen::Matrix3d WorldFromScanAxes(ScanUpAxis value) {
  Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
  if (value == ScanUpAxis::kY) {
    m << 1, 0, 0,  //
        0, 0, -1,  //
        0, 1, 0;
  } else if (value == ScanUpAxis::kX) {
    m << 0, 1, 0,  //
        0, 0, 1,   //
        1, 0, 0;
  }
  return m;
}

void ScanFitOptions::Validate(const std::string& where) const {
  auto fail = [&](const std::string& field, const std::string& value, const std::string& rule) {
    ThrowInputError((where.empty() ? "" : where + ": ") + "ScanFitOptions." + field + " = " + value, rule);
  };
  auto at_least = [&](const char* field, int value, int low) {
    if (value < low) fail(field, std::to_string(value), "must be >= " + std::to_string(low));
  };
  auto positive = [&](const char* field, double value) {
    if (!(std::isfinite(value) && value > 0.0)) fail(field, FormatDouble(value), "must be a finite number > 0 (m)");
  };
  at_least("coarse_points", coarse_points, 100);
  if (max_points != 0 && max_points < coarse_points) {
    fail("max_points", std::to_string(max_points), "must be 0 (all) or >= coarse_points (" + std::to_string(coarse_points) + ")");
  }
  if (heading_candidates < 1 || heading_candidates > 16) {
    fail("heading_candidates", std::to_string(heading_candidates), "must be in [1, 16]");
  }
  at_least("rigid_rounds", rigid_rounds, 1);
  at_least("pose_rounds", pose_rounds, 0);
  at_least("shape_rounds", shape_rounds, 0);
  at_least("full_rounds", full_rounds, 1);
  at_least("solver_iterations", solver_iterations, 1);
  positive("huber_scale", huber_scale);
  positive("outlier_gate", outlier_gate);
  if (!(normal_max_angle > 0.0 && normal_max_angle <= 90.0)) {
    fail("normal_max_angle", FormatDouble(normal_max_angle), "must be in (0, 90] degrees");
  }
  positive("floor_distance", floor_distance);
  at_least("min_floor_points", min_floor_points, 1);
  if (!(std::isfinite(symmetry_weight) && symmetry_weight >= 0.0)) {
    fail("symmetry_weight", FormatDouble(symmetry_weight), "must be a finite number >= 0 (m)");
  }
  if (!(std::isfinite(start_weight) && start_weight >= 0.0)) {
    fail("start_weight", FormatDouble(start_weight), "must be a finite number >= 0 (m)");
  }
  if (!(std::isfinite(pose_weight) && pose_weight >= 0.0)) {
    fail("pose_weight", FormatDouble(pose_weight), "must be a finite number >= 0 (m/rad)");
  }
  if (!(min_near_fraction > 0.0 && min_near_fraction <= 1.0)) {
    fail("min_near_fraction", FormatDouble(min_near_fraction), "must be in (0, 1]");
  }
  at_least("min_leg_points", min_leg_points, 1);
  at_least("threads", threads, 0);
}

void VisitFields(ScanFitOptions& o, OptionVisitor& v) {
  VisitChoice(v, {"scan_units", "Unit of the scan's coordinates (m, cm, mm); never guessed"}, &o.scan_units,
              kScanUnitsNames, "scan unit");
  VisitChoice(v, {"scan_up_axis", "Vertical axis of the scan (z, y, x); y and x are turned to z up"},
              &o.scan_up_axis, kScanUpAxisNames, "scan up axis");
  v.Field({"coarse_points", "Scan points of the coarse stages"}, &o.coarse_points);
  v.Field({"max_points", "Scan points of the last stage (0: all)"}, &o.max_points);
  v.Field({"heading_candidates", "Start headings tried about the vertical"}, &o.heading_candidates);
  v.Field({"rigid_rounds", "Closest-point rounds moving the root only", kNoFlag}, &o.rigid_rounds);
  v.Field({"pose_rounds", "Rounds moving the root and the joints", kNoFlag}, &o.pose_rounds);
  v.Field({"shape_rounds", "Rounds moving pose and shape on the coarse points", kNoFlag}, &o.shape_rounds);
  v.Field({"full_rounds", "Rounds on every scan point", kNoFlag}, &o.full_rounds);
  v.Field({"solver_iterations", "Levenberg-Marquardt iterations per round", kNoFlag}, &o.solver_iterations);
  v.Field({"huber_scale", "Huber loss scale on the point-to-plane distance, m"}, &o.huber_scale);
  v.Field({"outlier_gate", "Points farther from the model are outliers, m"}, &o.outlier_gate);
  v.Field({"normal_max_angle", "Largest angle between a scan normal and its triangle's, degrees", kNoFlag},
          &o.normal_max_angle);
  v.Field({"crop_floor", "Crop the floor plane and what lies below it"}, &o.crop_floor);
  v.Field({"floor_distance", "Points this close to the floor plane are floor, m", kNoFlag}, &o.floor_distance);
  v.Field({"min_floor_points", "Open floor points needed to accept a plane as the floor", kNoFlag},
          &o.min_floor_points);
  v.Field({"symmetry_weight", "Left/right shape prior, m per relative difference", kNoFlag}, &o.symmetry_weight);
  v.Field({"start_weight", "Pull of the shape to its start, m per relative change", kNoFlag}, &o.start_weight);
  v.Field({"pose_weight", "Pull of the joint angles to the standing pose, m per rad", kNoFlag}, &o.pose_weight);
  v.Field({"min_near_fraction", "Fraction of points near the model after the start alignment", kNoFlag},
          &o.min_near_fraction);
  v.Field({"min_leg_points", "Matched scan points each leg needs", kNoFlag}, &o.min_leg_points);
  v.Field({"threads", "Threads (0: LEGTRACK_THREADS or the cores)", kNoFlag}, &o.threads);
}

std::string ScanFitSummary::BriefReport() const {
  std::ostringstream out;
  out << "scan " << scan << ": " << CountOf(scan_points, "point") << " (normals: " << normals << "), "
      << floor_points << " floor, " << outlier_points << " outliers, " << unmatched_points << " unmatched, "
      << fitted_points << " fitted\n";
  if (!conversion.empty()) out << "converted: " << conversion << "\n";
  out << "start: scale " << FormatFixed(start_scale, 3) << ", heading " << FormatFixed(heading * 180.0 / M_PI, 1)
      << " deg (of " << headings_tried << " tried), cost " << FormatDouble(start_cost) << " m^2/point\n";
  out << CountOf(rounds, "round") << ", " << CountOf(solver_iterations, "solver iteration") << ", cost "
      << FormatDouble(final_cost) << " m^2/point; point-to-surface mean " << FormatFixed(1000.0 * mean_residual, 2)
      << " mm, median " << FormatFixed(1000.0 * median_residual, 2) << " mm, max "
      << FormatFixed(1000.0 * max_residual, 2) << " mm\n";
  for (const auto& w : warnings) out << "warning: " << w << "\n";
  return out.str();
}

ScanFitResult FitModelToScan(const LegModel& model, const ScanCloud& scan, const ScanFitOptions& options) {
  options.Validate();
  if (model.num_triangles() == 0) ThrowInputError(model.name(), "the model has no surface mesh to fit to a scan");
  const int threads = options.threads > 0 ? options.threads : DefaultThreadCount();
  const PreparedScan prepared = internal::PrepareScan(model, scan, options);
  const ScanFrame frame = FrameOf(prepared);
  const double scale = (frame.high - frame.low) / internal::ModelHeight(model);
  const std::vector<int> coarse = Strided(prepared.kept, options.coarse_points);
  const std::vector<int> full = Strided(prepared.kept, options.max_points);
  FitRunner runner(model, prepared, options, threads);

  ScanFitResult result;
  ScanFitSummary& s = result.summary;
  s.scan = scan.source;
  s.scan_points = static_cast<int>(scan.points.size());
  s.floor_points = prepared.floor_points;
  s.conversion = prepared.conversion;
  s.normals = scan.normals.empty() ? "none" : scan.normals_from;
  s.start_scale = scale;
  s.headings_tried = options.heading_candidates;

  FitState best = ChooseStart(model, frame, scale, coarse, options, &runner, &s);
  CheckNearModel(best, coarse, scan, options, &runner);

  runner.Stage(&best, coarse, FitStage::kPose, kPoseGateFactor * options.outlier_gate, options.pose_rounds);
  runner.Stage(&best, coarse, FitStage::kShape, options.outlier_gate, options.shape_rounds);
  runner.Stage(&best, full, FitStage::kShape, options.outlier_gate, options.full_rounds);

  std::vector<SurfaceMatch> matches;
  MatchCounts counts;
  s.final_cost = runner.Score(best, prepared.kept, options.outlier_gate, &matches, &counts);
  CheckLegCoverage(model, matches, scan, options);
  s.outlier_points = counts.far;
  s.unmatched_points = counts.unmatched;
  s.fitted_points = static_cast<int>(matches.size());
  s.rounds = runner.rounds();
  s.solver_iterations = runner.iterations();
  result.shape = best.shape;
  result.pose = LegPose::FromParameters(best.pose);
  result.subject = DefinitionWithShape(model, best.shape);
  Finish(model, prepared, matches, &result);
  AddWarnings(model, result, options, &s);
  return result;
}

ScanFitResult FitScanFile(const std::filesystem::path& scan_path, const LegModel& model,
                          const ScanFitOptions& options) {
  options.Validate();
  return FitModelToScan(model, ReadScanCloud(scan_path), options);
}

}  // namespace legtrack
