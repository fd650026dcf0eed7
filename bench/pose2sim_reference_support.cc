// Does the image support Pose2Sim's reference pose better or worse than the tracked one? The
// decisive check of the real-footage figures (docs/VALIDATION.md "Tracking real footage"): each pose
// drawn with our subject model in the rig and scored with the tracker's own measures, on the frames
// of bench/track_pose2sim.sh's session:
//
//   pose2sim_reference_support --session DIR --rig RIG.yaml --model SUBJECT.yaml [--tracked angles.csv]
//       --reference REF.mot --trc KEYPOINTS.trc [--prior PRIOR.yaml] [--frames A:B] [--every N]
//       [--rounds 6] [--retrack-rounds 30] --out SCORES.csv [--summary SUMMARY.md]
//
// The poses (variants) per frame:
//   tracked                   the tracked run's pose (angles.csv)
//   reference                 the reference's: its pelvis orientation (OpenSim's pelvis frame mapped to
//                             ours, in the TRC's axes: Pose2Sim's IK runs in the keypoints' frame,
//                             world (X, Y, Z) = TRC (Z, X, Y)) and joint angles (track/motion_compare.h,
//                             evaluate's names and signs), the pelvis origin placed so that the model's
//                             hip, knee, ankle, heel and toe points best meet the frame's keypoints
//                             (the OpenSim pelvis origin is not ours: ours is midway between the hips)
//   tracked_pelvis_reference_legs  the tracked pelvis with the reference's joint angles
//   retracked_from_reference  the tracker's solve of that frame started from the reference pose
//                             (joint limits applied), with the prior (--prior) and without it
//   retracked_from_tracked    the same from the tracked pose (the control: what one frame's solve
//                             does from a start the run itself reached)
//   tracked_pelvis_reference_thighs  the tracked pelvis, each hip's angles solved so that the thigh's
//                             world orientation is the reference's, the other joints the reference's
//   reference_angles_placed   the reference's joint angles, every joint held, the pelvis's six
//                             parameters solved by the tracker (no prior) to the images: the
//                             reference's angles placed as well as the images allow
//   tracked_angles_placed     the same for the tracked pose (the control)
// Without --tracked the variants built on the tracked run are left out (and the cross measures below
// are against the reference's own segmentation); without --prior the re-tracks with the prior.
//
// The measures, per camera and pose, with the tracker's segmentation (track/segmentation.h, its
// defaults) over one region per camera (the union of every variant's region of interest):
//   own   Phi started at the pose's silhouette and evolved `rounds` calls toward it (the tracker's
//         frame with the pose held): the share of the model's occluding contour points whose edge the
//         image's data term supports (EdgeSupported, the tracker's threshold and offset: its
//         edge_support), the silhouette's IoU with {Phi > 0}, and the energy per band pixel
//   cross the same edge support and IoU against the tracked pose's segmentation (the densities the
//         tracker itself had at that frame; it scores a swapped pose the same way)
// and per pose the mean distance of its knee and ankle centres to the keypoints.
//
// SCORES.csv: one row per frame, variant (the index in the list above, retracked_from_reference with
// the prior 3, without it 4, then 5, 6, ... in order) and camera (-1: the frame's cameras pooled: the
// points' share, the mean IoU and energy). The summary (also printed): per variant the means over the
// frames, and the frames where the reference is supported better than the tracked pose.
#include <CLI/CLI.hpp>
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "capture/session_io.h"
#include "capture/trc.h"
#include "core/atomic_file.h"
#include "bench/pose2sim_keypoints.h"
#include "core/cli.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/log.h"
#include "core/output_transaction.h"
#include "core/parallel.h"
#include "core/text.h"
#include "model/kinematics.h"
#include "model/motion_io.h"
#include "prior/parzen_prior.h"
#include "prior/prior_file.h"
#include "track/motion_compare.h"
#include "track/track_inputs.h"
#include "track/tracker.h"

namespace legtrack {
namespace {

constexpr double kDeg = 180.0 / M_PI;

enum Variant : int {
  kTracked,
  kReference,
  kTrackedPelvisReferenceLegs,
  kRetrackedFromReference,
  kRetrackedFromReferenceNoPrior,
  kRetrackedFromTracked,
  kTrackedPelvisReferenceThighs,
  kReferenceAnglesPlaced,
  kTrackedAnglesPlaced,
  kNumVariants
};
constexpr std::array<const char*, kNumVariants> kVariantNames = {
    "tracked", "reference", "tracked_pelvis_reference_legs", "retracked_from_reference",
    "retracked_from_reference_no_prior", "retracked_from_tracked", "tracked_pelvis_reference_thighs",
    "reference_angles_placed", "tracked_angles_placed"};

struct SupportOptions {
  // Segmentation calls per pose (>= 1): the tracker's max_rounds, 6.
  int rounds = 6;
  // Score every this many frames (>= 1). Default 5 (about 4 s a frame on 2 shared cores).
  int every = 5;
  // The tracker's options for the re-tracked variants: bench/track_pose2sim.yaml's (every camera kept,
  // min_support 0), else the defaults (prior weight 0.01).
  TrackerOptions tracker = [] {
    TrackerOptions o;
    o.min_support = 0.0;
    return o;
  }();
  // Rounds of the re-tracked variants' solve (>= 1; the tracker's settle rules may end it sooner):
  // more than the tracker's 6, so that a start the image does not hold can go where it leads.
  int retrack_rounds = 30;
  void Validate() const {
    if (retrack_rounds < 1) ThrowInputError("--retrack-rounds " + std::to_string(retrack_rounds), "must be >= 1");
    if (rounds < 1) ThrowInputError("--rounds " + std::to_string(rounds), "must be >= 1");
    if (every < 1) ThrowInputError("--every " + std::to_string(every), "must be >= 1");
    tracker.Validate();
  }
};

// OpenSim's ground as ReadComparedMotion maps it (model/motion_io.h: world = (X, -Z, Y)) to the TRC's
// axes (world = (Z, X, Y)): a quarter turn about z.
Eigen::Matrix3d TrcFromStandardWorld() {
  Eigen::Matrix3d r;
  r << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  return r;
}

struct Inputs {
  TrackInputs session;  // rig, session, cameras
  LegModel model;
  std::optional<Motion> tracked;  // without --tracked, the variants built on it are not scored
  ComparedMotion reference;
  Keypoints keypoints;
  std::optional<ParzenPrior> prior;
  std::vector<int> frames;
};

struct Paths {
  std::string session, rig, model, tracked, reference, trc, prior, frames, out, summary;
};

Inputs ReadInputs(const Paths& p, const SupportOptions& options) {
  Inputs in{TrackInputs{}, ReadSubjectModelWithMesh(p.model), std::nullopt, ReadComparedMotion(p.reference),
            Keypoints{}, std::nullopt, {}};
  if (!p.tracked.empty()) in.tracked.emplace(ReadMotionCsv(p.tracked));
  OpenSessionCameras(p.session, p.rig, {}, &in.session);
  CheckImageSizes(in.session);
  in.keypoints = ReadKeypoints(p.trc);
  if (!p.prior.empty()) in.prior.emplace(MakeParzenPrior(LoadPrior(p.prior)));
  if (!in.reference.HasPelvis()) {
    ThrowInputError(p.reference, "no pelvis coordinates (pelvis_tilt/list/rotation/tx/ty/tz)",
                    "give an OpenSim IK .mot with the pelvis");
  }
  const int begin = in.tracked ? in.tracked->first_frame : 0;
  const int end = in.tracked ? begin + static_cast<int>(in.tracked->NumFrames()) : in.keypoints.recording.NumFrames();
  const int last = std::min({static_cast<int>(in.reference.NumFrames()), in.keypoints.recording.NumFrames(), end}) - 1;
  int first = begin, to = last;
  ParseFrameRange(p.frames, "--frames", &first, &to);
  if (first < begin || to > last || first > to) {
    ThrowInputError("--frames " + p.frames, "not inside the frames all inputs have",
                    "give frames within " + std::to_string(begin) + ":" + std::to_string(last));
  }
  for (int f = first; f <= to; f += options.every) in.frames.push_back(f);
  return in;
}

// The reference pose of `frame` (the row of that number: the .mot's rows are the TRC's and the
// videos' frames) in the rig's world, its pelvis origin fitted to the keypoints. *origin_shift: the
// fitted origin less the OpenSim pelvis origin, in the pelvis frame (m).
LegPose ReferencePose(const Inputs& in, int frame, Eigen::Vector3d* origin_shift) {
  LegPose pose;
  pose.angles = in.reference.angles[frame];
  const Rigid3d& standard = in.reference.world_from_pelvis[frame];
  pose.world_from_pelvis.rotation = TrcFromStandardWorld() * standard.rotation;
  pose.world_from_pelvis.translation = Eigen::Vector3d::Zero();
  LegState state(in.model);
  UpdateKinematics(in.model, pose, &state);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double weights = 0.0;
  for (const KeypointTarget& t : KeypointTargets(in.model)) {
    const Eigen::Vector3d point = state.world_from_segment(t.segment) * t.point_in_segment;
    sum += t.weight * (in.keypoints.At(frame, t.keypoint) - point);
    weights += t.weight;
  }
  pose.world_from_pelvis.translation = sum / weights;
  *origin_shift = pose.world_from_pelvis.rotation.transpose() *
                  (pose.world_from_pelvis.translation - TrcFromStandardWorld() * standard.translation);
  return pose;
}

// Mean distance of the knee and ankle centres to the keypoints, m.
double KeypointDistance(const Inputs& in, const LegPose& pose, int frame) {
  LegState state(in.model);
  UpdateKinematics(in.model, pose, &state);
  double sum = 0.0;
  for (const auto& [segment, keypoint] : std::array<std::pair<const char*, const char*>, 4>{
           {{"shank_r", "RKnee"}, {"talus_r", "RAnkle"}, {"shank_l", "LKnee"}, {"talus_l", "LAnkle"}}}) {
    sum += (state.world_from_segment(in.model.SegmentIndex(segment)).translation - in.keypoints.At(frame, keypoint))
               .norm();
  }
  return sum / 4.0;
}

// The angle between the pelvis's left axis and the keypoints' right-to-left hip line, deg.
double HipLineAngle(const Inputs& in, const LegPose& pose, int frame) {
  const Eigen::Vector3d line = (in.keypoints.At(frame, "LHip") - in.keypoints.At(frame, "RHip")).normalized();
  return std::acos(std::clamp(line.dot(pose.world_from_pelvis.rotation.col(1)), -1.0, 1.0)) * kDeg;
}

// One pose's view and segmentation in one camera.
struct PoseView {
  ModelView view;
  LevelSetSegmenter segmenter;
  ImageF phi0, phi;
  const SegmentationSummary* summary = nullptr;
};

// The model's segments in groups, for the edge support per part of the leg.
enum Group : int { kPelvis, kThighR, kShankR, kFootR, kThighL, kShankL, kFootL, kNumGroups };
constexpr std::array<const char*, kNumGroups> kGroupNames = {"pelvis", "thigh_r", "shank_r", "foot_r",
                                                             "thigh_l", "shank_l", "foot_l"};
std::vector<int> SegmentGroups(const LegModel& model) {
  std::vector<int> groups(model.num_segments(), kPelvis);
  for (int s = 0; s < model.num_segments(); ++s) {
    const std::string& name = model.segment_name(s);
    if (name == "pelvis") continue;
    const bool left = name.size() > 2 && name.substr(name.size() - 2) == "_l";
    const int part = name.rfind("thigh", 0) == 0 ? 0 : name.rfind("shank", 0) == 0 ? 1 : 2;
    groups[s] = (left ? kThighL : kThighR) + part;
  }
  return groups;
}

struct ViewScore {
  double edge_own = 0.0, iou_own = 0.0, energy_own = 0.0, edge_cross = 0.0, iou_cross = 0.0;
  int points = 0, supported_own = 0, supported_cross = 0;
  std::array<int, kNumGroups> group_points{}, group_supported{};  // own segmentation
};

void Draw(const LegModel& model, const LegPose& pose, const Camera& camera, ModelView* view) {
  LegState state(model);
  UpdateKinematics(model, pose, &state);
  TriMesh mesh;
  PoseMeshInto(model, state, &mesh);
  view->Render(model, mesh, state.world_from_segment(0), camera);
}

// Phi started at the drawn silhouette and evolved `rounds` calls toward it over `roi`.
void Segment(const ImageU8& image, const PixelRect& roi, int rounds, PoseView* v) {
  const float outside = -static_cast<float>(v->segmenter.options().distance_clamp);
  v->phi0.Resize(image.width, image.height, 1, outside);
  v->segmenter.ShapeFromMask(v->view.mask(), roi, &v->phi0);
  v->phi = v->phi0;
  for (int r = 0; r < rounds; ++r) v->summary = &v->segmenter.Evolve(image, v->phi0, roi, &v->phi);
}

double Iou(const ImageU8& mask, const ImageF& phi, const PixelRect& roi) {
  int both = 0, either = 0;
  for (int y = roi.y0; y < roi.y1; ++y) {
    for (int x = roi.x0; x < roi.x1; ++x) {
      const size_t i = static_cast<size_t>(y) * mask.width + x;
      const bool a = mask.data[i] != 0, b = phi.data[i] > 0.0f;
      both += a && b;
      either += a || b;
    }
  }
  return either > 0 ? double(both) / either : 0.0;
}

// The view's contour points whose edge the segmenter's data term supports; per group into *score when
// given.
int SupportedPoints(const ModelView& view, const LevelSetSegmenter& segmenter, const ImageU8& image,
                    const TrackerOptions& o, const std::vector<int>& groups, ViewScore* score = nullptr) {
  int supported = 0;
  for (const ModelContourPoint& p : view.contour()) {
    const bool yes = EdgeSupported(segmenter, image, p.pixel, p.normal, o.support_threshold, o.support_offset);
    supported += yes;
    if (score == nullptr) continue;
    ++score->group_points[groups[p.segment]];
    score->group_supported[groups[p.segment]] += yes;
  }
  return supported;
}

// Every variant scored in one camera (see the file comment).
std::vector<ViewScore> ScoreCamera(const LegModel& model, const std::vector<LegPose>& poses,
                                   const std::array<bool, kNumVariants>& scored, const Camera& camera,
                                   const ImageU8& image, const SupportOptions& options) {
  const TrackerOptions& o = options.tracker;
  const std::vector<int> groups = SegmentGroups(model);
  std::vector<PoseView> views(poses.size());
  PixelRect roi;
  for (size_t v = 0; v < poses.size(); ++v) {
    if (!scored[v] && v != kTracked) continue;
    views[v].segmenter = LevelSetSegmenter(o.segmentation);
    Draw(model, poses[v], camera, &views[v].view);
    const PixelRect& r = views[v].view.roi();
    if (r.empty()) continue;
    roi = roi.empty() ? r : PixelRect{std::min(roi.x0, r.x0), std::min(roi.y0, r.y0), std::max(roi.x1, r.x1),
                                      std::max(roi.y1, r.y1)};
  }
  std::vector<ViewScore> scores(poses.size());
  if (roi.empty()) return scores;
  for (size_t v = 0; v < poses.size(); ++v) {
    if (scored[v] || v == kTracked) Segment(image, roi, options.rounds, &views[v]);
  }
  const PoseView& tracked = views[kTracked];  // the reference itself without a tracked run
  for (size_t v = 0; v < poses.size(); ++v) {
    if (!scored[v]) continue;
    ViewScore& s = scores[v];
    s.points = static_cast<int>(views[v].view.contour().size());
    s.supported_own = SupportedPoints(views[v].view, views[v].segmenter, image, o, groups, &s);
    s.supported_cross = SupportedPoints(views[v].view, tracked.segmenter, image, o, groups);
    s.edge_own = s.points > 0 ? double(s.supported_own) / s.points : 0.0;
    s.edge_cross = s.points > 0 ? double(s.supported_cross) / s.points : 0.0;
    s.iou_own = Iou(views[v].view.mask(), views[v].phi, roi);
    s.iou_cross = Iou(views[v].view.mask(), tracked.phi, roi);
    const SegmentationSummary& seg = *views[v].summary;
    s.energy_own = seg.band_pixels > 0 ? seg.energy / seg.band_pixels : 0.0;
  }
  return scores;
}

// The cameras pooled: the points' shares, the mean IoU and energy.
ViewScore Pool(const std::vector<ViewScore>& cameras) {
  ViewScore p;
  for (const ViewScore& s : cameras) {
    p.points += s.points;
    p.supported_own += s.supported_own;
    p.supported_cross += s.supported_cross;
    p.iou_own += s.iou_own / cameras.size();
    p.iou_cross += s.iou_cross / cameras.size();
    p.energy_own += s.energy_own / cameras.size();
    for (int g = 0; g < kNumGroups; ++g) {
      p.group_points[g] += s.group_points[g];
      p.group_supported[g] += s.group_supported[g];
    }
  }
  p.edge_own = p.points > 0 ? double(p.supported_own) / p.points : 0.0;
  p.edge_cross = p.points > 0 ? double(p.supported_cross) / p.points : 0.0;
  return p;
}

// The tracked pelvis with the reference's thighs: each hip's three angles solved (Gauss-Newton,
// numerical derivatives, from the reference's angles) so that the thigh's world orientation is the
// reference's; the knees, ankles and subtalar joints keep the reference's angles.
LegPose WithReferenceThighs(const LegModel& model, const LegPose& pelvis_pose, const LegPose& reference) {
  LegState reference_state(model), state(model);
  UpdateKinematics(model, reference, &reference_state);
  LegPose pose = pelvis_pose;
  pose.angles = reference.angles;
  for (const auto& [name, hip] : std::array<std::pair<const char*, int>, 2>{{{"thigh_r", kHipFlexionR},
                                                                             {"thigh_l", kHipFlexionL}}}) {
    const int segment = model.SegmentIndex(name);
    const Eigen::Matrix3d target = reference_state.world_from_segment(segment).rotation;
    auto residual = [&](const LegPose& p) {
      UpdateKinematics(model, p, &state);
      return Eigen::Vector3d(LogSO3(target.transpose() * state.world_from_segment(segment).rotation));
    };
    for (int iteration = 0; iteration < 30; ++iteration) {
      const Eigen::Vector3d r = residual(pose);
      if (r.norm() < 1e-10) break;
      Eigen::Matrix3d jacobian;
      for (int k = 0; k < 3; ++k) {
        LegPose q = pose;
        q.angles[hip + k] += 1e-7;
        jacobian.col(k) = (residual(q) - r) / 1e-7;
      }
      pose.angles.segment<3>(hip) -= jacobian.colPivHouseholderQr().solve(r);
    }
  }
  return pose;
}

// The angle between the long axes (z) of a segment at two poses, deg.
double AxisAngle(const LegModel& model, const LegPose& a, const LegPose& b, const char* segment) {
  LegState sa(model), sb(model);
  UpdateKinematics(model, a, &sa);
  UpdateKinematics(model, b, &sb);
  const int s = model.SegmentIndex(segment);
  const double c = sa.world_from_segment(s).rotation.col(2).dot(sb.world_from_segment(s).rotation.col(2));
  return std::acos(std::clamp(c, -1.0, 1.0)) * kDeg;
}

// The model with every joint held at `angles` (limits lower = upper): the tracker's solve then moves
// the pelvis only.
LegModel HeldAt(const LegModel& model, const JointAngles& angles) {
  LegModelDefinition definition = model.definition();
  for (SegmentDefinition& segment : definition.segments) {
    for (JointDefinition& joint : segment.joints) {
      const double a = angles[JointIndexFromName(joint.name)];
      joint.limit = {a, a};
    }
  }
  return LegModel::FromDefinition(std::move(definition), model.name() + " (joints held)");
}

// A pose's joint angles placed as well as the image allows: the tracker's solve (no prior) of the
// frame from `start` with every joint held, so that only the pelvis's six parameters move.
LegPose Placed(const Inputs& in, const LegPose& start, const std::vector<const ImageU8*>& images,
               const SupportOptions& options) {
  const LegModel held = HeldAt(in.model, start.angles);
  TrackerOptions o = options.tracker;
  o.use_prior = false;
  o.check_swap = false;
  o.max_rounds = options.retrack_rounds;
  Tracker tracker(held, in.session.rig, nullptr, o);
  tracker.Reset(start);
  LegPose placed = tracker.Track(images).pose;
  placed.angles = start.angles;
  return placed;
}

// One frame's solve by the tracker from `start` (no velocity, joint limits applied).
LegPose Retrack(Tracker* tracker, const LegModel& model, LegPose start, const std::vector<const ImageU8*>& images) {
  start.angles = model.ClampToLimits(start.angles);
  tracker->Reset(start);
  return tracker->Track(images).pose;
}

struct FrameScores {
  int frame = 0;
  std::array<LegPose, kNumVariants> poses;
  std::array<bool, kNumVariants> scored{};
  std::array<double, kNumVariants> keypoint_distance{};
  std::array<std::vector<ViewScore>, kNumVariants> cameras;  // rig order
  std::array<ViewScore, kNumVariants> pooled;
  Eigen::Vector3d origin_shift = Eigen::Vector3d::Zero();
  double hip_line_reference = 0.0, hip_line_tracked = 0.0;
  std::array<double, 2> thigh_axis{}, shank_axis{};  // tracked against reference, deg, right and left
};

// The joint-angle differences of a pose to the reference, deg: hip flexion right, left, knee left.
std::array<double, 3> ToReference(const FrameScores& f, int v) {
  const JointAngles d = (f.poses[v].angles - f.poses[kReference].angles) * kDeg;
  return {d[kHipFlexionR], d[kHipFlexionL], d[kKneeAngleL]};
}

double PelvisAngleToReference(const FrameScores& f, int v) {
  return LogSO3(f.poses[v].world_from_pelvis.rotation.transpose() * f.poses[kReference].world_from_pelvis.rotation)
             .norm() *
         kDeg;
}

// The frame's images in rig order (the session's frame of the tick `frame`).
void LoadFrame(const Inputs& in, int frame, SessionFrameLoader* loader, std::vector<ImageU8>* images,
               std::vector<const ImageU8*>* pointers) {
  const auto& matches = in.session.session->matches();
  const auto it = std::find_if(matches.begin(), matches.end(), [&](const MatchedFrame& m) { return m.tick == frame; });
  images->resize(in.session.rig.cameras.size());
  pointers->assign(images->size(), nullptr);
  if (it == matches.end()) return;
  for (size_t c = 0; c < images->size(); ++c) {
    const int f = it->frames[in.session.session_camera[c]];
    if (f < 0) continue;
    loader->LoadInto(in.session.camera_names[c], f, &(*images)[c]);
    (*pointers)[c] = &(*images)[c];
  }
}

struct Trackers {
  std::unique_ptr<Tracker> with_prior, without_prior;
};

Trackers MakeTrackers(const Inputs& in, const SupportOptions& options) {
  Trackers t;
  TrackerOptions with = options.tracker;
  with.max_rounds = options.retrack_rounds;
  TrackerOptions without = with;
  without.use_prior = false;
  t.without_prior = std::make_unique<Tracker>(in.model, in.session.rig, nullptr, without);
  if (in.prior) t.with_prior = std::make_unique<Tracker>(in.model, in.session.rig, &*in.prior, with);
  return t;
}

// The frame's poses (see the file comment); those that cannot be made (no tracked run, no prior) are
// marked not scored.
void MakePoses(const Inputs& in, const std::vector<const ImageU8*>& images, Trackers* trackers,
               const SupportOptions& options, FrameScores* f) {
  f->poses[kReference] = ReferencePose(in, f->frame, &f->origin_shift);
  f->scored.fill(true);
  if (in.tracked) {
    f->poses[kTracked] = in.tracked->poses[f->frame - in.tracked->first_frame];
  } else {
    f->poses[kTracked] = f->poses[kReference];
    for (int v : {kTracked, kTrackedPelvisReferenceLegs, kTrackedPelvisReferenceThighs, kRetrackedFromTracked,
                  kTrackedAnglesPlaced}) {
      f->scored[v] = false;
    }
  }
  if (!trackers->with_prior) f->scored[kRetrackedFromReference] = f->scored[kRetrackedFromTracked] = false;
  for (int v = 0; v < kNumVariants; ++v) f->poses[v] = f->scored[v] ? f->poses[v] : f->poses[kTracked];
  if (f->scored[kTrackedPelvisReferenceLegs]) {
    f->poses[kTrackedPelvisReferenceLegs].angles = f->poses[kReference].angles;
    f->poses[kTrackedPelvisReferenceThighs] = WithReferenceThighs(in.model, f->poses[kTracked], f->poses[kReference]);
    f->poses[kTrackedAnglesPlaced] = Placed(in, f->poses[kTracked], images, options);
  }
  f->poses[kReferenceAnglesPlaced] = Placed(in, f->poses[kReference], images, options);
  if (f->scored[kRetrackedFromReference]) {
    f->poses[kRetrackedFromReference] = Retrack(trackers->with_prior.get(), in.model, f->poses[kReference], images);
  }
  if (f->scored[kRetrackedFromTracked]) {
    f->poses[kRetrackedFromTracked] = Retrack(trackers->with_prior.get(), in.model, f->poses[kTracked], images);
  }
  f->poses[kRetrackedFromReferenceNoPrior] =
      Retrack(trackers->without_prior.get(), in.model, f->poses[kReference], images);
  for (int side = 0; side < 2; ++side) {
    f->thigh_axis[side] = AxisAngle(in.model, f->poses[kTracked], f->poses[kReference], side ? "thigh_l" : "thigh_r");
    f->shank_axis[side] = AxisAngle(in.model, f->poses[kTracked], f->poses[kReference], side ? "shank_l" : "shank_r");
  }
}

FrameScores ScoreFrame(const Inputs& in, int frame, const std::vector<const ImageU8*>& images, Trackers* trackers,
                       const SupportOptions& options) {
  FrameScores f;
  f.frame = frame;
  MakePoses(in, images, trackers, options, &f);
  const std::vector<LegPose> poses(f.poses.begin(), f.poses.end());
  const Rig& rig = in.session.rig;
  std::vector<std::vector<ViewScore>> per_camera(rig.cameras.size());
  ParallelFor(0, static_cast<int64_t>(rig.cameras.size()), [&](int64_t c) {
    if (images[c] != nullptr) per_camera[c] = ScoreCamera(in.model, poses, f.scored, rig.cameras[c], *images[c], options);
  }, {.num_threads = options.tracker.num_threads});
  for (int v = 0; v < kNumVariants; ++v) {
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      f.cameras[v].push_back(per_camera[c].empty() ? ViewScore{} : per_camera[c][v]);
    }
    f.pooled[v] = Pool(f.cameras[v]);
    f.keypoint_distance[v] = KeypointDistance(in, f.poses[v], frame);
  }
  f.hip_line_reference = HipLineAngle(in, f.poses[kReference], frame);
  f.hip_line_tracked = HipLineAngle(in, f.poses[kTracked], frame);
  return f;
}

std::vector<std::string> CsvHeader() {
  return {"frame", "variant", "camera", "edge_support_own", "iou_own", "energy_per_band_pixel", "edge_support_cross",
          "iou_cross", "contour_points", "keypoint_distance_m", "hip_flexion_r_minus_reference_deg",
          "hip_flexion_l_minus_reference_deg", "knee_angle_l_minus_reference_deg", "pelvis_to_reference_deg",
          "edge_support_pelvis", "edge_support_thigh_r", "edge_support_shank_r", "edge_support_foot_r",
          "edge_support_thigh_l", "edge_support_shank_l", "edge_support_foot_l"};
}

double GroupSupport(const ViewScore& s, int group) {
  return s.group_points[group] > 0 ? double(s.group_supported[group]) / s.group_points[group] : std::nan("");
}

void AddRows(const FrameScores& f, std::vector<std::vector<double>>* rows) {
  for (int v = 0; v < kNumVariants; ++v) {
    if (!f.scored[v]) continue;
    const std::array<double, 3> d = ToReference(f, v);
    const double pelvis = PelvisAngleToReference(f, v);
    for (int c = -1; c < static_cast<int>(f.cameras[v].size()); ++c) {
      const ViewScore& s = c < 0 ? f.pooled[v] : f.cameras[v][c];
      rows->push_back({double(f.frame), double(v), double(c), s.edge_own, s.iou_own, s.energy_own, s.edge_cross,
                       s.iou_cross, double(s.points), f.keypoint_distance[v], d[0], d[1], d[2], pelvis});
      for (int g = 0; g < kNumGroups; ++g) rows->back().push_back(GroupSupport(s, g));
    }
  }
}

// Per variant the means over the frames (Markdown table).
std::string VariantTable(const std::vector<FrameScores>& frames) {
  std::ostringstream s;
  s << "| pose | edge support (own) | IoU (own) | energy / band px | edge support (tracked's seg.) | IoU (tracked's "
       "seg.) | knee/ankle to keypoints (cm) | hip flexion r / l, knee l minus reference (deg, mean abs) | pelvis "
       "to reference (deg) |\n| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |\n";
  for (int v = 0; v < kNumVariants; ++v) {
    std::array<double, 9> m{};
    int n = 0;
    for (const FrameScores& f : frames) {
      if (!f.scored[v]) continue;
      const ViewScore& p = f.pooled[v];
      const std::array<double, 3> d = ToReference(f, v);
      const std::array<double, 9> x = {p.edge_own, p.iou_own, p.energy_own, p.edge_cross, p.iou_cross,
                                       100 * f.keypoint_distance[v], std::abs(d[0]), std::abs(d[1]), std::abs(d[2])};
      for (size_t k = 0; k < m.size(); ++k) m[k] += x[k];
      ++n;
    }
    if (n == 0) continue;
    double pelvis = 0.0;
    for (const FrameScores& f : frames) pelvis += f.scored[v] ? PelvisAngleToReference(f, v) / n : 0.0;
    for (double& x : m) x /= n;
    s << "| " << kVariantNames[v] << " | " << FormatFixed(m[0], 3) << " | " << FormatFixed(m[1], 3) << " | " << FormatFixed(m[2], 2)
      << " | " << FormatFixed(m[3], 3) << " | " << FormatFixed(m[4], 3) << " | " << FormatFixed(m[5], 1) << " | " << FormatFixed(m[6], 1)
      << " / " << FormatFixed(m[7], 1) << ", " << FormatFixed(m[8], 1) << " | " << FormatFixed(pelvis, 1) << " |\n";
  }
  return s.str();
}

// Per camera: the tracked and the reference pose's own edge support, means over the frames.
std::string CameraTable(const std::vector<FrameScores>& frames, const Rig& rig) {
  std::ostringstream s;
  s << "| camera | tracked edge support | reference edge support | tracked IoU | reference IoU |\n"
       "| --- | ---: | ---: | ---: | ---: |\n";
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    std::array<double, 4> m{};
    for (const FrameScores& f : frames) {
      m[0] += f.cameras[kTracked][c].edge_own / frames.size();
      m[1] += f.cameras[kReference][c].edge_own / frames.size();
      m[2] += f.cameras[kTracked][c].iou_own / frames.size();
      m[3] += f.cameras[kReference][c].iou_own / frames.size();
    }
    s << "| " << rig.cameras[c].name << " | " << FormatFixed(m[0], 3) << " | " << FormatFixed(m[1], 3) << " | " << FormatFixed(m[2], 3)
      << " | " << FormatFixed(m[3], 3) << " |\n";
  }
  return s.str();
}

// Per variant the own edge support of each part of the leg, the frames and cameras pooled.
std::string GroupTable(const std::vector<FrameScores>& frames) {
  std::ostringstream t;
  t << "| pose |";
  for (const char* g : kGroupNames) t << " " << g << " |";
  t << "\n| --- |";
  for (int g = 0; g < kNumGroups; ++g) t << " ---: |";
  t << "\n";
  for (int v = 0; v < kNumVariants; ++v) {
    ViewScore pooled;
    for (const FrameScores& f : frames) {
      if (!f.scored[v]) continue;
      for (int g = 0; g < kNumGroups; ++g) {
        pooled.group_points[g] += f.pooled[v].group_points[g];
        pooled.group_supported[g] += f.pooled[v].group_supported[g];
      }
    }
    if (pooled.group_points[kThighR] == 0) continue;
    t << "| " << kVariantNames[v] << " |";
    for (int g = 0; g < kNumGroups; ++g) t << " " << FormatFixed(GroupSupport(pooled, g), 3) << " |";
    t << "\n";
  }
  return t.str();
}

// The standard deviation over the frames (the offset-removed RMSE).
double Spread(const std::vector<double>& x) {
  double mean = 0.0, sq = 0.0;
  for (double v : x) mean += v / x.size();
  for (double v : x) sq += (v - mean) * (v - mean) / x.size();
  return std::sqrt(sq);
}

// Hip flexion, tracked - reference, split into the pelvis's part (the reference's thighs on the tracked
// pelvis, minus the reference) and the thighs' part (tracked minus that), offset-removed RMSE.
std::string Decomposition(const std::vector<FrameScores>& frames) {
  std::array<std::vector<double>, 6> e;
  std::array<double, 4> axes{};
  for (const FrameScores& f : frames) {
    const std::array<double, 3> all = ToReference(f, kTracked), pelvis = ToReference(f, kTrackedPelvisReferenceThighs);
    for (int side = 0; side < 2; ++side) {
      e[3 * side].push_back(all[side]);
      e[3 * side + 1].push_back(pelvis[side]);
      e[3 * side + 2].push_back(all[side] - pelvis[side]);
      axes[side] += f.thigh_axis[side] / frames.size();
      axes[2 + side] += f.shank_axis[side] / frames.size();
    }
  }
  std::ostringstream s;
  s << "Hip flexion, tracked minus reference, offset-removed RMSE over these frames (deg): right " << FormatFixed(Spread(e[0]), 1)
    << " = pelvis part " << FormatFixed(Spread(e[1]), 1) << " with thigh part " << FormatFixed(Spread(e[2]), 1) << "; left "
    << FormatFixed(Spread(e[3]), 1) << " = pelvis part " << FormatFixed(Spread(e[4]), 1) << " with thigh part "
    << FormatFixed(Spread(e[5]), 1) << " (pelvis part: the reference's thighs on the tracked pelvis, minus the "
    << "reference). Mean angle between the tracked and the reference long axes (deg): thigh " << FormatFixed(axes[0], 1)
    << " / " << FormatFixed(axes[1], 1) << ", shank " << FormatFixed(axes[2], 1) << " / " << FormatFixed(axes[3], 1)
    << " (right / left).\n";
  return s.str();
}

std::string Summary(const std::vector<FrameScores>& frames, const Inputs& in) {
  std::vector<int> reference_better;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  double line_reference = 0.0, line_tracked = 0.0;
  for (const FrameScores& f : frames) {
    if (f.pooled[kReference].edge_own > f.pooled[kTracked].edge_own) reference_better.push_back(f.frame);
    shift += f.origin_shift / frames.size();
    line_reference += f.hip_line_reference / frames.size();
    line_tracked += f.hip_line_tracked / frames.size();
  }
  std::ostringstream s;
  s << "# The image's support of the reference pose against the tracked one\n\n"
    << CountOf(frames.size(), "frame") << " scored (" << frames.front().frame << "-" << frames.back().frame
    << "), " << CountOf(in.session.rig.cameras.size(), "camera") << ". Means over the frames, the cameras pooled.\n\n"
    << VariantTable(frames) << "\n";
  if (!in.tracked) {
    s << "No tracked run given: the cross measures are against the reference's own segmentation.\n\n"
      << "Edge support (own segmentation) per part of the leg:\n\n" << GroupTable(frames);
    return s.str();
  }
  s << CameraTable(frames, in.session.rig) << "\n"
    << "Edge support (own segmentation) per part of the leg:\n\n" << GroupTable(frames) << "\n"
    << Decomposition(frames) << "\n"
    << "Frames where the reference's own edge support exceeds the tracked pose's: "
    << (reference_better.empty() ? std::string("none") : FormatFrameRanges(reference_better)) << " ("
    << reference_better.size() << " of " << frames.size() << ").\n\n"
    << "Axes check: the reference pelvis origin, fitted to the keypoints, lies (" << FormatFixed(100 * shift.x(), 1) << ", "
    << FormatFixed(100 * shift.y(), 1) << ", " << FormatFixed(100 * shift.z(), 1)
    << ") cm from OpenSim's (pelvis frame: forward, left, up); the pelvis's left axis is " << FormatFixed(line_reference, 1)
    << " deg (reference) and " << FormatFixed(line_tracked, 1) << " deg (tracked) from the keypoints' hip line.\n";
  return s.str();
}

int Run(const Paths& paths, const SupportOptions& options) {
  options.Validate();
  CheckOutputFile(paths.out, "--out");
  if (!paths.summary.empty()) CheckOutputFile(paths.summary, "--summary");
  const Inputs in = ReadInputs(paths, options);
  Trackers trackers = MakeTrackers(in, options);
  SessionFrameLoader loader(*in.session.session, ColorMode::kBgr, &in.session.rig);
  std::vector<ImageU8> images;
  std::vector<const ImageU8*> pointers;
  std::vector<FrameScores> frames;
  std::vector<std::vector<double>> rows;
  for (const int frame : in.frames) {
    LoadFrame(in, frame, &loader, &images, &pointers);
    frames.push_back(ScoreFrame(in, frame, pointers, &trackers, options));
    AddRows(frames.back(), &rows);
    const FrameScores& f = frames.back();
    LogInfo("frame " + std::to_string(frame) + ": edge support tracked " + FormatFixed(f.pooled[kTracked].edge_own, 3) +
            ", reference " + FormatFixed(f.pooled[kReference].edge_own, 3));
  }
  const std::string summary = Summary(frames, in);
  std::vector<std::string> comments = {"pose2sim_reference_support: variant 0, 1, ... = "};
  for (int v = 0; v < kNumVariants; ++v) comments[0] += std::string(v ? ", " : "") + kVariantNames[v];
  comments.push_back("camera -1: the frame's cameras pooled; otherwise the rig's camera index");
  OutputTransaction transaction;
  WriteNumericCsv(paths.out, CsvHeader(), rows, comments);
  if (!paths.summary.empty()) WriteFileAtomically(paths.summary, summary);
  transaction.Commit();
  std::cout << summary;
  return 0;
}

int Main(int argc, char** argv) {
  CLI::App app{"Pose2Sim's reference pose against the tracked one, scored in the images (docs/VALIDATION.md)"};
  Paths p;
  SupportOptions options;
  app.add_option("--session", p.session, "Session folder (bench/track_pose2sim.sh's)")->required();
  app.add_option("--rig", p.rig, "rig.yaml")->required();
  app.add_option("--model", p.model, "Subject model YAML (with its mesh)")->required();
  app.add_option("--tracked", p.tracked, "angles.csv of the tracked run (without it: the reference's variants only)");
  app.add_option("--reference", p.reference, "Pose2Sim's OpenSim IK .mot")->required();
  app.add_option("--trc", p.trc, "Pose2Sim's keypoint TRC (the pelvis origin's fit)")->required();
  app.add_option("--prior", p.prior, "Prior YAML: also re-track from the reference with the prior");
  app.add_option("--frames", p.frames, "A:B, inclusive (default: every frame all inputs have)");
  app.add_option("--every", options.every, "Score every Nth frame (default 5)");
  app.add_option("--rounds", options.rounds, "Segmentation calls per pose (default 6, the tracker's max_rounds)");
  app.add_option("--retrack-rounds", options.retrack_rounds, "Rounds of the re-tracked variants' solve (default 30)");
  app.add_option("--threads", options.tracker.num_threads, "Threads (0: all cores)");
  app.add_option("--out", p.out, "Scores CSV to write")->required();
  app.add_option("--summary", p.summary, "Summary (Markdown) to write; it is printed either way");
  CLI11_PARSE(app, argc, argv);
  return Run(p, options);
}

}  // namespace
}  // namespace legtrack

int main(int argc, char** argv) {
  return legtrack::RunMain([&] { return legtrack::Main(argc, argv); });
}
