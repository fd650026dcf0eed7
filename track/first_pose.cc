#include "track/first_pose.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <sstream>

#include "core/enum_names.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/parallel.h"
#include "core/text.h"
#include "model/anthropometry.h"
#include "model/kinematics.h"
#include "model/motion.h"
#include "track/model_view.h"
#include "track/region_score.h"

namespace legtrack {
namespace {

using internal::IntegralHistogram;
using internal::RegionContrast;
using internal::RegionHistogram;

constexpr EnumName<Posture> kPostureNames[] = {
    {Posture::kStanding, "standing"},
    {Posture::kWalking, "walking"},
};

constexpr double kRadToDeg = 180.0 / M_PI;

Eigen::Matrix3d RotationZ(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

// A posture's template: the joint angles and the pelvis height that puts its lowest point on the floor.
struct PoseTemplate {
  std::string name;
  JointAngles angles = JointAngles::Zero();
  double pelvis_height = 0.0;
};

// `value` to the decimals of `step` (0.001: three).
std::string Rounded(double value, double step) {
  const int decimals = std::max(0, static_cast<int>(std::lround(-std::log10(step))));
  return FormatFixed(value, decimals);
}

// The lowest posed vertex (world z) of the model at `angles` with the pelvis upright at the origin.
double LowestPoint(const LegModel& model, const JointAngles& angles) {
  LegState state(model);
  LegPose pose;
  pose.angles = angles;
  UpdateKinematics(model, pose, &state);
  PoseVertices(model, &state);
  double lowest = 0.0;
  for (const Eigen::Vector3d& v : state.vertices_in_world()) lowest = std::min(lowest, v.z());
  return lowest;
}

std::vector<PoseTemplate> PostureTemplates(const LegModel& model, const FirstPoseOptions& o) {
  std::vector<PoseTemplate> templates;
  if (o.posture == Posture::kStanding) {
    for (int k = 0; k < o.standing_stances; ++k) {
      JointAngles angles = JointAngles::Zero();
      const double abduction = k * o.stance_step;
      angles[kHipAdductionR] = angles[kHipAdductionL] = -abduction;  // adduction < 0: abduction
      templates.push_back({k == 0 ? std::string("standing") : "standing, each hip abducted " +
                               Rounded(abduction * kRadToDeg, 1.0) + " deg",
                           model.ClampToLimits(angles), 0.0});
    }
  } else {
    for (int k = 0; k < o.walking_phases; ++k) {
      const double phase = static_cast<double>(k) / o.walking_phases;
      templates.push_back({"walking phase " + Rounded(phase, 0.001), model.ClampToLimits(NormativeWalkingAngles(phase)), 0.0});
    }
  }
  for (PoseTemplate& t : templates) t.pelvis_height = -LowestPoint(model, t.angles);
  return templates;
}

// The standing model's size: its height from the floor to the hip centres and its cylinder radius.
struct PersonSize {
  double hip_height = 0.0;
  double body_height = 0.0;  // hip height / 0.530 (model/anthropometry.h drillis_contini::kHipHeight)
  double radius = 0.0;
};

PersonSize SizeOf(const LegModel& model, const FirstPoseOptions& o) {
  PersonSize size;
  size.hip_height = -LowestPoint(model, JointAngles::Zero());
  size.body_height = size.hip_height / drillis_contini::kHipHeight;
  if (o.cylinder_radius > 0.0) {
    size.radius = o.cylinder_radius;
    return size;
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (const Eigen::Vector3d& v : model.definition().mesh.vertices) lo = lo.cwiseMin(v), hi = hi.cwiseMax(v);
  size.radius = 0.25 * ((hi.x() - lo.x()) + (hi.y() - lo.y()));
  return size;
}

// The box a vertical cylinder (floor to hip height at floor point `p`) covers in `camera`, with the
// bands of its width beside it. False when it is not wholly inside the image.
bool CylinderBoxes(const Camera& camera, const Eigen::Vector2d& p, const PersonSize& size, PixelRect* box,
                   PixelRect* left, PixelRect* right, PixelRect* below) {
  const Eigen::Vector3d bottom(p.x(), p.y(), 0.0), top(p.x(), p.y(), size.hip_height);
  Eigen::Vector2d b, t;
  if (!camera.Project(bottom, &b) || !camera.Project(top, &t)) return false;
  const Eigen::Vector3d mid_in_cam = camera.cam_from_world * (0.5 * (bottom + top));
  if (mid_in_cam.z() <= 0.0) return false;
  const double w = camera.fx * size.radius / mid_in_cam.z();
  const double x0 = std::min(b.x(), t.x()) - w, x1 = std::max(b.x(), t.x()) + w;
  const double y0 = std::min(b.y(), t.y()), y1 = std::max(b.y(), t.y());
  const double band = std::max(2.0, w);
  if (x0 - band < 0.0 || x1 + band > camera.width || y0 < 0.0 || y1 + band > camera.height || y1 - y0 < 4.0) {
    return false;
  }
  auto px = [](double v) { return static_cast<int>(std::lround(v)); };
  *box = {px(x0), px(y0), px(x1), px(y1)};
  *left = {px(x0 - band), px(y0), px(x0), px(y1)};
  *right = {px(x1), px(y0), px(x1 + band), px(y1)};
  *below = {px(x0 - band), px(y1), px(x1 + band), px(y1 + band)};
  return true;
}

// The box OpenCV's person detector would give a person of the model's height standing at floor point
// `p` in `camera`: its window holds the person (96 of its 128 rows) with 16 rows above and below and
// is half as wide as high. False when the point or the head is behind the camera.
bool PersonWindow(const Camera& camera, const Eigen::Vector2d& p, const PersonSize& size, PersonBox* box) {
  Eigen::Vector2d b, t;
  if (!camera.Project(Eigen::Vector3d(p.x(), p.y(), 0.0), &b) ||
      !camera.Project(Eigen::Vector3d(p.x(), p.y(), size.body_height), &t)) {
    return false;
  }
  const double h = std::abs(b.y() - t.y()), margin = h / 6.0, cx = 0.5 * (b.x() + t.x());
  const double height = h + 2.0 * margin;
  *box = {cx - 0.25 * height, std::min(b.y(), t.y()) - margin, cx + 0.25 * height, std::max(b.y(), t.y()) + margin, 0.0};
  return true;
}

// The detector's agreement with a person at `p`: over the cameras with a detected person, the mean of
// the best box's IoU with PersonWindow; 0 without detections.
double DetectionScore(const Rig& rig, const std::vector<std::vector<PersonBox>>& people, const Eigen::Vector2d& p,
                      const PersonSize& size, double min_iou, std::vector<double>* per_camera = nullptr) {
  double sum = 0.0;
  int cameras = 0, agreeing = 0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    if (people[c].empty()) continue;
    ++cameras;
    PersonBox window;
    if (!PersonWindow(rig.cameras[c], p, size, &window)) continue;
    double best = 0.0;
    for (const PersonBox& box : people[c]) best = std::max(best, BoxIoU(window, box));
    sum += best;
    agreeing += best >= min_iou;
    if (per_camera != nullptr) (*per_camera)[c] = best;
  }
  // A box in one camera fixes a ray, not a point: without a second camera's box agreeing, a false
  // box (a poster, a person-like patch of noise) would pull the search along its ray, as it did on
  // the simulated jumping sessions, where the detector misses the person with raised arms and finds
  // false boxes in one or two cameras. Then the contrast alone decides.
  if (agreeing < 2) return 0.0;
  return sum / cameras;
}

// Step 1's score of a floor point: the mean over the cameras with an image of the cylinder box's
// contrast with the bands beside it (-1 when a camera does not see the whole cylinder), plus the
// detection score times `detector_weight`.
double FloorScore(const Rig& rig, const std::vector<IntegralHistogram>& integrals, std::span<const ImageU8* const> images,
                  const std::vector<std::vector<PersonBox>>& people, const FirstPoseOptions& options,
                  const Eigen::Vector2d& p, const PersonSize& size) {
  double score = 0.0;
  int cameras = 0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    if (images[c] == nullptr) continue;
    PixelRect box, left, right, below;
    if (!CylinderBoxes(rig.cameras[c], p, size, &box, &left, &right, &below)) return -1.0;
    RegionHistogram outside = integrals[c].Histogram(left);
    outside.Add(integrals[c].Histogram(right));
    outside.Add(integrals[c].Histogram(below));
    score += RegionContrast(integrals[c].Histogram(box), outside);
    ++cameras;
  }
  if (cameras == 0) return -1.0;
  const double w = options.detector_weight;
  return score / cameras + (w > 0.0 ? w * DetectionScore(rig, people, p, size, options.detector_min_iou) : 0.0);
}

struct FloorResult {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  double score = -1.0;
  int points = 0;
};

// The best point of a square grid (centre, half side, step), scored in parallel.
FloorResult SearchGrid(const Rig& rig, const std::vector<IntegralHistogram>& integrals, std::span<const ImageU8* const> images,
                       const std::vector<std::vector<PersonBox>>& people, const FirstPoseOptions& options,
                       const PersonSize& size, const Eigen::Vector2d& centre, double half, double step,
                       const ParallelOptions& parallel) {
  const int n = 2 * static_cast<int>(std::ceil(half / step)) + 1;
  std::vector<double> scores(static_cast<size_t>(n) * n, -1.0);
  ParallelForRanges(0, static_cast<int64_t>(scores.size()), [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) {
      const Eigen::Vector2d p = centre + step * Eigen::Vector2d(i % n - n / 2, i / n - n / 2);
      scores[i] = FloorScore(rig, integrals, images, people, options, p, size);
    }
  }, {.num_threads = parallel.num_threads, .grain = 256});
  FloorResult r;
  for (size_t i = 0; i < scores.size(); ++i) {
    if (scores[i] < 0.0) continue;
    ++r.points;
    if (scores[i] > r.score) {
      r.score = scores[i];
      r.position = centre + step * Eigen::Vector2d(static_cast<int>(i % n) - n / 2, static_cast<int>(i / n) - n / 2);
    }
  }
  return r;
}

// Hip angles (flexion, adduction, rotation of one side, from `first`) that give the thigh the world
// rotation `target` under the pelvis of `pose`: Gauss-Newton on the rotation's log with a numeric
// Jacobian (a few kinematics updates), within the joint limits.
void FitHipToThigh(const LegModel& model, int first, const Eigen::Matrix3d& target, LegPose* pose, LegState* state) {
  const int thigh = model.joint_segment(first);
  auto residual = [&](const LegPose& p) {
    UpdateKinematics(model, p, state);
    return Eigen::Vector3d(LogSO3(target.transpose() * state->world_from_segment(thigh).rotation));
  };
  constexpr double kStep = 1e-6;
  for (int iteration = 0; iteration < 6; ++iteration) {
    const Eigen::Vector3d r = residual(*pose);
    if (r.norm() < 1e-7) break;
    Eigen::Matrix3d J;
    for (int k = 0; k < 3; ++k) {
      LegPose q = *pose;
      q.angles(first + k) += kStep;
      J.col(k) = (residual(q) - r) / kStep;
    }
    pose->angles.segment<3>(first) -= J.colPivHouseholderQr().solve(r);
    pose->angles = model.ClampToLimits(pose->angles);
  }
}

// The pose with the pelvis upright (its tilt and obliquity removed, its heading kept, about its
// origin) and both thighs where they were: the silhouette barely tells the pelvis's tilt from both
// hips' flexion (docs/METHODS.md), so each refinement pass starts from it levelled.
LegPose LevelPelvis(const LegModel& model, const LegPose& pose) {
  LegState state(model);
  UpdateKinematics(model, pose, &state);
  const Eigen::Matrix3d thigh_r = state.world_from_segment(model.joint_segment(kHipFlexionR)).rotation;
  const Eigen::Matrix3d thigh_l = state.world_from_segment(model.joint_segment(kHipFlexionL)).rotation;
  const Eigen::Matrix3d& R = pose.world_from_pelvis.rotation;
  LegPose level = pose;
  level.world_from_pelvis.rotation = RotationZ(std::atan2(R(1, 0), R(0, 0)));
  FitHipToThigh(model, kHipFlexionR, thigh_r, &level, &state);
  FitHipToThigh(model, kHipFlexionL, thigh_l, &level, &state);
  return level;
}

}  // namespace

const char* PostureToString(Posture posture) { return EnumToName(kPostureNames, posture); }
Posture StringToPosture(const std::string& name, const std::string& where) {
  return EnumFromName(kPostureNames, name, where, "posture");
}

TrackerOptions FirstPoseOptions::DefaultTrackerOptions() {
  TrackerOptions t;
  t.max_rounds = 10;
  t.use_prior = false;
  return t;
}

void FirstPoseOptions::Validate() const {
  auto fail = [](const char* field, const auto& value, const char* rule) {
    std::ostringstream where;
    where << "FirstPoseOptions." << field << " = " << value;
    ThrowInputError(where.str(), rule);
  };
  auto positive = [](double v) { return v > 0.0 && std::isfinite(v); };
  if (!positive(grid_step)) fail("grid_step", grid_step, "must be > 0 (m)");
  if (!positive(fine_step) || fine_step > grid_step) fail("fine_step", fine_step, "must be > 0 and at most grid_step (m)");
  if (!(search_margin >= 0.0) || !std::isfinite(search_margin)) fail("search_margin", search_margin, "must be >= 0 (m)");
  if (!(cylinder_radius >= 0.0) || !std::isfinite(cylinder_radius)) {
    fail("cylinder_radius", cylinder_radius, "must be >= 0 (m; 0: from the model)");
  }
  if (!(detector_weight >= 0.0) || !std::isfinite(detector_weight)) {
    fail("detector_weight", detector_weight, "must be >= 0 (0: contrast only)");
  }
  if (!(detector_min_iou >= 0.0 && detector_min_iou <= 1.0)) fail("detector_min_iou", detector_min_iou, "must be in [0, 1]");
  detector.Validate();
  if (headings < 2) fail("headings", headings, "must be >= 2");
  if (walking_phases < 1) fail("walking_phases", walking_phases, "must be >= 1");
  if (standing_stances < 1) fail("standing_stances", standing_stances, "must be >= 1");
  if (!(stance_step > 0.0 && stance_step <= 0.5)) fail("stance_step", stance_step, "must be in (0, 0.5] (rad)");
  if (refine_candidates < 1) fail("refine_candidates", refine_candidates, "must be >= 1");
  if (refine_passes < 1) fail("refine_passes", refine_passes, "must be >= 1");
  if (polish_passes < 0) fail("polish_passes", polish_passes, "must be >= 0");
  if (!positive(polish_settle_translation)) fail("polish_settle_translation", polish_settle_translation, "must be > 0 (m)");
  if (!positive(polish_settle_angle)) fail("polish_settle_angle", polish_settle_angle, "must be > 0 (rad)");
  if (num_threads < 0) fail("num_threads", num_threads, "must be >= 0 (0: all cores)");
  tracker.Validate();
}

void VisitFields(FirstPoseOptions& o, OptionVisitor& v) {
  VisitChoice(v, {"posture", "The subject's posture in the frame: standing or walking"}, &o.posture, kPostureNames,
              "posture");
  v.Field({"grid_step", "Floor grid of the position search, m", kNoFlag}, &o.grid_step);
  v.Field({"fine_step", "The finer grid around its best point, m", kNoFlag}, &o.fine_step);
  v.Field({"search_margin", "Search this far beyond the farthest camera from the cameras' centroid, m", kNoFlag},
          &o.search_margin);
  v.Field({"cylinder_radius", "The person's cylinder radius in the position search, m (0: from the model)", kNoFlag},
          &o.cylinder_radius);
  v.Field({"detector_weight", "Weight of the person detector's boxes in the position search (0: off)", kNoFlag},
          &o.detector_weight);
  v.Field({"detector_min_iou", "A camera's box agrees with a floor point from this IoU on", kNoFlag}, &o.detector_min_iou);
  v.Section({"detector", "The person detector (track/person_detector.h)", kNoFlag}, [&] { VisitFields(o.detector, v); });
  v.Field({"headings", "Orientations tried per full turn"}, &o.headings);
  v.Field({"walking_phases", "Gait phases tried for walking", kNoFlag}, &o.walking_phases);
  v.Field({"standing_stances", "Stance widths tried for standing (hips abducted 0, 1, ... steps)", kNoFlag},
          &o.standing_stances);
  v.Field({"stance_step", "Hip abduction between the standing stances, rad", kNoFlag}, &o.stance_step);
  v.Field({"refine_candidates", "Candidates refined by the tracker"}, &o.refine_candidates);
  v.Field({"refine_passes", "Tracker calls per refined candidate", kNoFlag}, &o.refine_passes);
  v.Field({"polish_passes", "Further tracker calls on the chosen candidate, until it settles", kNoFlag},
          &o.polish_passes);
  v.Field({"polish_settle_translation", "The polish stops when a call moves the pelvis less than this, m", kNoFlag},
          &o.polish_settle_translation);
  v.Field({"polish_settle_angle", "... and every angle less than this, rad", kNoFlag}, &o.polish_settle_angle);
  v.Field({"level_pelvis", "Level the pelvis after each tracker call (tilt and obliquity 0, thighs kept)", kNoFlag},
          &o.level_pelvis);
  v.Field({"num_threads", "Threads (0: all cores)", "--threads"}, &o.num_threads);
  v.Section({"tracker", "The refinement's tracker options (track/tracker.h)", kNoFlag}, [&] { VisitFields(o.tracker, v); });
}

std::string FirstPoseSummary::BriefReport() const {
  std::ostringstream s;
  const Eigen::Vector3d& t = pose.world_from_pelvis.translation;
  s << "first pose: pelvis at (" << Rounded(t.x(), 0.001) << ", " << Rounded(t.y(), 0.001) << ", "
    << Rounded(t.z(), 0.001) << ") m";
  if (best >= 0) {
    s << ", from " << candidates[best].posture << " at heading "
      << Rounded(candidates[best].heading * kRadToDeg, 1.0) << " deg";
  }
  s << ", fit score " << Rounded(fit_score, 0.001) << " (" << CountOf(candidates.size(), "candidate") << " tried";
  if (polish_passes > 0) {
    s << "; polished in " << CountOf(polish_passes, "tracker call") << (polish_settled ? "" : ", not settled");
  }
  s << ")";
  return s.str();
}

struct FirstPoseFinder::Impl {
  struct Worker {
    explicit Worker(const LegModel& m, const Rig& rig, const ModelViewOptions& o) : state(m) {
      for (size_t c = 0; c < rig.cameras.size(); ++c) views.emplace_back(o);
    }
    LegState state;
    TriMesh mesh;
    std::vector<ModelView> views;
  };

  Impl(const LegModel& m, const Rig& r, const ParzenPrior* p, const FirstPoseOptions& o)
      : model(m), rig(r), options(o), tracker(m, r, p, o.tracker) {
    parallel.num_threads = o.num_threads;
    for (int w = 0; w < MaxWorkers(parallel); ++w) workers.push_back(std::make_unique<Worker>(m, r, o.tracker.model_view));
  }

  FloorResult FindPosition(std::span<const ImageU8* const> images, const PersonSize& size);
  double RegionScore(const LegPose& pose, std::span<const ImageU8* const> images, Worker* worker,
                     std::vector<double>* per_camera = nullptr) const;
  std::vector<FirstPoseCandidate> Candidates(const Eigen::Vector2d& position, std::span<const ImageU8* const> images);
  FrameResult Refine(const LegPose& start, std::span<const ImageU8* const> images, FirstPoseCandidate* candidate);
  FrameResult Polish(std::span<const ImageU8* const> images, FirstPoseCandidate* candidate, FirstPoseSummary* summary);
  void Describe(std::span<const ImageU8* const> images, FirstPoseSummary* summary);

  const LegModel& model;
  const Rig& rig;
  FirstPoseOptions options;
  Tracker tracker;
  ParallelOptions parallel;
  std::vector<std::unique_ptr<Worker>> workers;
  std::vector<std::vector<PersonBox>> people;  // per camera, the person detector's boxes of the frame
};

FloorResult FirstPoseFinder::Impl::FindPosition(std::span<const ImageU8* const> images, const PersonSize& size) {
  std::vector<IntegralHistogram> integrals(rig.cameras.size());
  people.assign(rig.cameras.size(), {});
  ParallelFor(0, static_cast<int64_t>(rig.cameras.size()), [&](int64_t c) {
    if (images[c] == nullptr) return;
    integrals[c].Set(*images[c]);
    if (options.detector_weight > 0.0) people[c] = DetectPeople(*images[c], options.detector);
  }, parallel);
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
  for (const Camera& camera : rig.cameras) centroid += camera.CentreInWorld().head<2>();
  centroid /= static_cast<double>(rig.cameras.size());
  double reach = 0.0;
  for (const Camera& camera : rig.cameras) reach = std::max(reach, (camera.CentreInWorld().head<2>() - centroid).norm());
  FloorResult coarse = SearchGrid(rig, integrals, images, people, options, size, centroid, reach + options.search_margin,
                                  options.grid_step, parallel);
  if (coarse.points == 0) return coarse;
  const FloorResult fine = SearchGrid(rig, integrals, images, people, options, size, coarse.position, options.grid_step,
                                      options.fine_step, parallel);
  if (fine.score > coarse.score) coarse.position = fine.position, coarse.score = fine.score;
  return coarse;
}

double FirstPoseFinder::Impl::RegionScore(const LegPose& pose, std::span<const ImageU8* const> images, Worker* w,
                                          std::vector<double>* per_camera) const {
  UpdateKinematics(model, pose, &w->state);
  PoseMeshInto(model, w->state, &w->mesh);
  if (per_camera != nullptr) per_camera->assign(rig.cameras.size(), 0.0);
  double score = 0.0;
  int cameras = 0;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    if (images[c] == nullptr) continue;
    ModelView& view = w->views[c];
    view.Render(model, w->mesh, w->state.world_from_segment(0), rig.cameras[c]);
    RegionHistogram inside, outside;
    if (!view.roi().empty()) internal::MaskRegionHistograms(*images[c], view.mask(), view.roi(), &inside, &outside);
    const double s = RegionContrast(inside, outside);
    if (per_camera != nullptr) (*per_camera)[c] = s;
    score += s;
    ++cameras;
  }
  return cameras > 0 ? score / cameras : 0.0;
}

std::vector<FirstPoseCandidate> FirstPoseFinder::Impl::Candidates(const Eigen::Vector2d& position,
                                                                  std::span<const ImageU8* const> images) {
  std::vector<FirstPoseCandidate> candidates;
  for (const PoseTemplate& t : PostureTemplates(model, options)) {
    for (int h = 0; h < options.headings; ++h) {
      FirstPoseCandidate c;
      c.posture = t.name;
      c.heading = 2.0 * M_PI * h / options.headings;
      c.start.angles = t.angles;
      c.start.world_from_pelvis = Rigid3d(RotationZ(c.heading), Eigen::Vector3d(position.x(), position.y(), t.pelvis_height));
      c.pose = c.start;
      candidates.push_back(c);
    }
  }
  ParallelFor(0, static_cast<int64_t>(candidates.size()), [&](int64_t i) {
    candidates[i].region_score = RegionScore(candidates[i].start, images, workers[WorkerIndex()].get());
  }, parallel);
  return candidates;
}

namespace {

// A refined candidate's figures from the tracker's last call.
void ScoreRefined(const FrameResult& r, FirstPoseCandidate* candidate) {
  double fit = 0.0;
  int cameras = 0;
  for (const CameraFrameResult& c : r.cameras) {
    if (!c.has_image) continue;
    fit += c.confidence;
    ++cameras;
  }
  candidate->refined = true;
  candidate->pose = r.pose;
  candidate->fit_score = cameras > 0 ? fit / cameras : 0.0;
  candidate->edge_support = r.edge_support;
}

}  // namespace

FrameResult FirstPoseFinder::Impl::Refine(const LegPose& start, std::span<const ImageU8* const> images,
                                          FirstPoseCandidate* candidate) {
  tracker.Reset(start);
  FrameResult r;
  for (int pass = 0; pass < options.refine_passes; ++pass) {
    r = tracker.Track(images);
    if (options.level_pelvis) r.pose = LevelPelvis(model, r.pose);
    tracker.Reset(r.pose);
  }
  ScoreRefined(r, candidate);
  return r;
}

// Step 4: tracker calls from the chosen candidate's refined pose until a call hardly moves it. The
// best-supported pose of the calls (by the fit score, the refined pose included) is kept: on small
// noisy images the calls can drift a few degrees from a better start. The tracker's Phi is then the
// last call's (the pictures' segmentation; the views are drawn at the kept pose by Describe).
FrameResult FirstPoseFinder::Impl::Polish(std::span<const ImageU8* const> images, FirstPoseCandidate* candidate,
                                          FirstPoseSummary* summary) {
  tracker.Reset(candidate->pose);
  FrameResult r, best;
  FirstPoseCandidate scored = *candidate;
  LegPose last = candidate->pose;
  for (int pass = 0; pass < options.polish_passes; ++pass) {
    r = tracker.Track(images);
    if (options.level_pelvis) r.pose = LevelPelvis(model, r.pose);
    tracker.Reset(r.pose);
    ++summary->polish_passes;
    ScoreRefined(r, &scored);
    // A better-supported pose replaces the candidate's; the first call's figures stand in for the
    // refined pose's until then (the candidate's own call left the tracker long ago).
    const bool better = scored.fit_score > candidate->fit_score;
    if (better) *candidate = scored;
    if (better || pass == 0) {
      best = r;
      best.pose = candidate->pose;
    }
    const double moved = (r.pose.world_from_pelvis.translation - last.world_from_pelvis.translation).norm();
    double turned = LogSO3(last.world_from_pelvis.rotation.transpose() * r.pose.world_from_pelvis.rotation).norm();
    for (int j = 0; j < kNumJoints; ++j) turned = std::max(turned, std::abs(r.pose.angles[j] - last.angles[j]));
    last = r.pose;
    if (moved < options.polish_settle_translation && turned < options.polish_settle_angle) {
      summary->polish_settled = true;
      break;
    }
  }
  return best;
}

// Per camera at the found pose: the tracker's figures, the region score and the silhouette's IoU
// with the segmentation's {Phi > 0} inside the view's region of interest.
void FirstPoseFinder::Impl::Describe(std::span<const ImageU8* const> images, FirstPoseSummary* summary) {
  std::vector<double> region;
  RegionScore(summary->pose, images, workers[0].get(), &region);
  summary->cameras.assign(rig.cameras.size(), FirstPoseCamera{});
  std::vector<double> person_iou(rig.cameras.size(), 0.0);
  DetectionScore(rig, people, summary->floor_position, SizeOf(model, options), options.detector_min_iou, &person_iou);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    FirstPoseCamera& cam = summary->cameras[c];
    const CameraFrameResult& r = summary->refinement.cameras[c];
    cam.has_image = r.has_image;
    cam.used = r.used;
    cam.confidence = r.confidence;
    cam.note = r.note;
    cam.region_score = region[c];
    cam.people = static_cast<int>(people[c].size());
    cam.person_iou = person_iou[c];
    if (!r.has_image) continue;
    const ModelView& view = workers[0]->views[c];
    const ImageF& phi = tracker.phi(static_cast<int>(c));
    const PixelRect& roi = view.roi();
    int both = 0, either = 0;
    for (int y = roi.y0; y < roi.y1; ++y) {
      const std::uint8_t* m = view.mask().Pixel(0, y);
      const float* p = phi.Pixel(0, y);
      for (int x = roi.x0; x < roi.x1; ++x) {
        const bool a = m[x] != 0, b = p[x] > 0.0f;
        both += a && b;
        either += a || b;
      }
    }
    cam.iou = either > 0 ? double(both) / either : 0.0;
    if (cam.confidence < options.tracker.min_support) {
      summary->warnings.push_back(rig.cameras[c].name + ": the image supports little of the found pose's contour "
                                  "(confidence " + Rounded(cam.confidence, 0.01) + "): is the person in its view?");
    }
  }
}

FirstPoseFinder::FirstPoseFinder(const LegModel& model, const Rig& rig, const ParzenPrior* prior,
                                 const FirstPoseOptions& options) {
  options.Validate();
  impl_ = std::make_unique<Impl>(model, rig, prior, options);
}
FirstPoseFinder::~FirstPoseFinder() = default;

const Tracker& FirstPoseFinder::tracker() const { return impl_->tracker; }
const ModelView& FirstPoseFinder::view(int camera) const { return impl_->workers[0]->views[camera]; }

FirstPoseSummary FirstPoseFinder::Find(std::span<const ImageU8* const> images) {
  Impl& m = *impl_;
  if (images.size() != m.rig.cameras.size()) {
    ThrowInputError("FirstPoseFinder::Find", "got " + std::to_string(images.size()) + " images for " +
                                                 std::to_string(m.rig.cameras.size()) + " cameras");
  }
  const int with_image = static_cast<int>(std::count_if(images.begin(), images.end(), [](auto* i) { return i != nullptr; }));
  if (with_image < 2) {
    ThrowInputError("the frame searched", "has images of " + CountOf(with_image, "camera"),
                    "The first pose needs at least two cameras' images of one frame");
  }
  FirstPoseSummary summary;
  const PersonSize size = SizeOf(m.model, m.options);
  const FloorResult floor = m.FindPosition(images, size);
  if (floor.points == 0) {
    ThrowInputError("the rig's cameras", "no floor point of the search area is seen whole by every camera",
                    "Check the rig's floor frame (world z up, floor z = 0, metres) and that the cameras view a "
                    "common volume");
  }
  summary.floor_position = floor.position;
  summary.floor_score = floor.score;
  summary.floor_points = floor.points;
  summary.candidates = m.Candidates(floor.position, images);
  std::vector<int> order(summary.candidates.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    return summary.candidates[a].region_score > summary.candidates[b].region_score;
  });
  order.resize(std::min<size_t>(order.size(), m.options.refine_candidates));
  for (int i : order) {
    FirstPoseCandidate& c = summary.candidates[i];
    m.Refine(c.start, images, &c);
    if (summary.best < 0 || c.fit_score > summary.candidates[summary.best].fit_score) summary.best = i;
  }
  // The tracker is left at the best candidate's result (its views and Phi for the pictures).
  FirstPoseCandidate& best = summary.candidates[summary.best];
  summary.refinement = m.options.polish_passes > 0 ? m.Polish(images, &best, &summary) : m.Refine(best.start, images, &best);
  summary.pose = summary.candidates[summary.best].pose;
  summary.fit_score = summary.candidates[summary.best].fit_score;
  m.Describe(images, &summary);
  return summary;
}

}  // namespace legtrack
