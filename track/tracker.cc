#include "track/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/option_fields.h"
#include "core/parallel.h"
#include "core/text.h"
#include "model/kinematics.h"
#include "prior/parzen_prior.h"

namespace legtrack {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// The rotation and translation change between two poses (rad, m).
void PoseChange(const LegPose& a, const LegPose& b, double* angle, double* translation) {
  const double root = LogSO3(b.world_from_pelvis.rotation * a.world_from_pelvis.rotation.transpose()).norm();
  *angle = std::max(root, (b.angles - a.angles).cwiseAbs().maxCoeff());
  *translation = (b.world_from_pelvis.translation - a.world_from_pelvis.translation).norm();
}

// The tracker's edge test (track/segmentation.h EdgeSupported) at its options' threshold and offset.
bool EdgeSupported(const LevelSetSegmenter& segmenter, const ImageU8& image, const Eigen::Vector2d& pixel,
                   const Eigen::Vector2d& normal, const TrackerOptions& o) {
  return EdgeSupported(segmenter, image, pixel, normal, o.support_threshold, o.support_offset);
}

// A running level: the mean of the first `window` values, then an exponential average over `window`.
void UpdateLevel(double value, int window, double* level, int* frames) {
  *level += (value - *level) / std::min(*frames + 1, window);
  ++*frames;
}

FrameTiming Add(const FrameTiming& a, const FrameTiming& b) {
  return {a.render + b.render, a.segmentation + b.segmentation, a.matching + b.matching, a.solve + b.solve,
          a.total + b.total};
}

// Counts the matches of `matcher`'s last Match that the image supports (TrackerOptions).
void ScoreSupport(const LevelSetSegmenter& segmenter, const ImageU8& image, const ContourMatcher& matcher,
                  double tolerance, const TrackerOptions& o, MatchingSummary* s) {
  s->supported = 0;
  s->supported_within_tolerance = 0;
  const auto& pixels = matcher.matched_pixels();
  const auto& normals = matcher.matched_normals();
  const auto& distances = matcher.matched_distances();
  tolerance *= SupportScale(image);
  for (size_t i = 0; i < pixels.size(); ++i) {
    if (!EdgeSupported(segmenter, image, pixels[i], normals[i], o)) continue;
    ++s->supported;
    if (std::abs(distances[i]) <= tolerance) ++s->supported_within_tolerance;
  }
}

}  // namespace

LegPose SwapLegs(const LegPose& pose) {
  LegPose out = pose;
  out.angles.head<6>() = pose.angles.tail<6>();
  out.angles.tail<6>() = pose.angles.head<6>();
  return out;
}

void TrackerOptions::Validate() const {
  segmentation.Validate();
  model_view.Validate();
  matching.Validate();
  solver.Validate();
  auto fail = [](const char* field, const auto& value, const char* rule) {
    std::ostringstream where;
    where << "TrackerOptions." << field << " = " << value;
    ThrowInputError(where.str(), rule);
  };
  if (max_rounds < 1) fail("max_rounds", max_rounds, "must be >= 1");
  if (!(settle_angle > 0.0) || !std::isfinite(settle_angle)) fail("settle_angle", settle_angle, "must be > 0 (rad)");
  if (!(settle_translation > 0.0) || !std::isfinite(settle_translation)) {
    fail("settle_translation", settle_translation, "must be > 0 (m)");
  }
  if (min_matches < 1) fail("min_matches", min_matches, "must be >= 1");
  if (!(lost_confidence >= 0.0 && lost_confidence <= 1.0)) fail("lost_confidence", lost_confidence, "must be in [0, 1]");
  if (!(swap_margin >= 0.0 && swap_margin <= 1.0)) fail("swap_margin", swap_margin, "must be in [0, 1]");
  if (!(energy_drop >= 0.0 && energy_drop < 1.0)) fail("energy_drop", energy_drop, "must be in [0, 1) (0: off)");
  if (energy_window < 2) fail("energy_window", energy_window, "must be >= 2 (frames)");
  if (lost_cameras < 1) fail("lost_cameras", lost_cameras, "must be >= 1");
  if (swap_recheck_every < 0) fail("swap_recheck_every", swap_recheck_every, "must be >= 0 (0: no periodic re-track)");
  if (!(swap_support_drop >= 0.0 && swap_support_drop <= 1.0)) {
    fail("swap_support_drop", swap_support_drop, "must be in [0, 1]");
  }
  if (!(support_threshold > 0.0) || !std::isfinite(support_threshold)) {
    fail("support_threshold", support_threshold, "must be a finite number > 0");
  }
  if (!(support_offset > 0.0) || !std::isfinite(support_offset)) fail("support_offset", support_offset, "must be > 0 (px)");
  if (!(min_support >= 0.0 && min_support <= 1.0)) fail("min_support", min_support, "must be in [0, 1]");
  if (num_threads < 0) fail("num_threads", num_threads, "must be >= 0 (0: all cores)");
}

void VisitFields(TrackerOptions& o, OptionVisitor& v) {
  v.Field({"use_prior", "Leave the pose prior's rows out of the solve (the paper's failure case)", "!--no-prior"},
          &o.use_prior);
  v.Field({"constant_velocity", "Start each frame from the constant-velocity prediction", kNoFlag},
          &o.constant_velocity);
  v.Field({"max_rounds", "Segmentation / pose alternations per frame", kNoFlag}, &o.max_rounds);
  v.Field({"settle_angle", "A round changing the pose by less than this settles the frame, rad", kNoFlag},
          &o.settle_angle);
  v.Field({"settle_translation", "... and the pelvis by less than this, m", kNoFlag}, &o.settle_translation);
  v.Field({"min_matches", "A camera with fewer correspondences is left out of the frame", kNoFlag}, &o.min_matches);
  v.Field({"support_threshold", "Data term a match's edge needs inside (and minus outside)", kNoFlag},
          &o.support_threshold);
  v.Field({"support_offset", "Distance of those samples from the edge, px", kNoFlag}, &o.support_offset);
  v.Field({"min_support", "Share of supported matches below which a camera is left out", kNoFlag}, &o.min_support);
  v.Field({"lost_confidence", "Overall confidence below this flags the frame as lost", kNoFlag}, &o.lost_confidence);
  v.Field({"check_swap", "Check every frame whether the legs may have swapped", kNoFlag}, &o.check_swap);
  v.Field({"swap_margin", "Edge support a swapped pose must gain to be flagged", kNoFlag}, &o.swap_margin);
  v.Field({"correct_swap", "Track frames again from the legs exchanged and keep the better supported result", kNoFlag},
          &o.correct_swap);
  v.Field({"swap_recheck_every", "Frames between two such re-tracks (0: at the start and on a drop only)", kNoFlag},
          &o.swap_recheck_every);
  v.Field({"swap_support_drop", "Edge support below this share of its running level asks for a re-track", kNoFlag},
          &o.swap_support_drop);
  v.Field({"energy_drop", "A camera whose segmentation energy falls below this share of its running level is distrusted (0: off)",
           kNoFlag},
          &o.energy_drop);
  v.Field({"energy_window", "Frames in a camera's running energy level", kNoFlag}, &o.energy_window);
  v.Field({"lost_cameras", "A frame with this many distrusted cameras is lost", kNoFlag}, &o.lost_cameras);
  v.Field({"pelvis_level", "The pelvis rows hold the pelvis level (false: at the first pose's tilt and list)",
           kNoFlag},
          &o.pelvis_level);
  v.Field({"num_threads", "Threads over the cameras (0: all cores)", "--threads"}, &o.num_threads);
  v.Section({"segmentation", "Level-set segmentation (section 2.2)", kNoFlag}, [&] { VisitFields(o.segmentation, v); });
  v.Section({"model_view", "The projected model", kNoFlag}, [&] { VisitFields(o.model_view, v); });
  v.Section({"matching", "Contour correspondences", kNoFlag}, [&] { VisitFields(o.matching, v); });
  v.Section({"solver", "Pose solver (section 2.3, prior rows of section 3)", "--"}, [&] { VisitFields(o.solver, v); });
}

struct Tracker::Impl {
  struct CameraState {
    CameraState(const TrackerOptions& o)
        : view(o.model_view), segmenter(o.segmentation), matcher(o.matching), check_matcher(o.matching) {}
    ModelView view;
    LevelSetSegmenter segmenter;
    ContourMatcher matcher;
    ContourMatcher check_matcher;  // the final-pose and swap checks (keeps matcher's overlay points)
    ImageF phi0, phi;
    PixelRect valid;  // where phi has been evolved this frame
    std::vector<Correspondence> correspondences;
    std::vector<Correspondence> scratch;
    CameraFrameResult result;
    double energy_level = 0.0;  // running level of the energy per band pixel (see the header)
    int level_frames = 0;
  };

  Impl(const LegModel& m, const Rig& r, const ParzenPrior* p, const TrackerOptions& o)
      : model(m), rig(r), prior(p), options(o), solver(m, o.solver), state(m) {
    for (size_t c = 0; c < rig.cameras.size(); ++c) cameras.push_back(std::make_unique<CameraState>(options));
    parallel.num_threads = options.num_threads;
  }

  // One round's per-camera work at `pose`: draw, evolve, match.
  void RunViews(std::span<const ImageU8* const> images, bool first_round, FrameTiming* timing) {
    const auto t0 = Clock::now();
    PoseMeshInto(model, state, &posed_mesh);
    std::vector<double>& seconds = view_seconds;
    seconds.assign(3 * cameras.size(), 0.0);
    ParallelFor(0, static_cast<int64_t>(cameras.size()), [&](int64_t c) {
      CameraState& cam = *cameras[c];
      cam.correspondences.clear();
      if (images[c] == nullptr) return;
      const Camera& camera = rig.cameras[c];
      const auto a = Clock::now();
      cam.view.Render(model, posed_mesh, state.world_from_segment(0), camera);
      const PixelRect& roi = cam.view.roi();
      if (roi.empty()) return;
      cam.segmenter.ShapeFromMask(cam.view.mask(), roi, &cam.phi0);
      cam.phi.Reshape(camera.width, camera.height, 1);
      const auto b = Clock::now();
      FillNewRoi(cam.phi0, roi, first_round ? PixelRect{} : cam.valid, &cam.phi);
      cam.valid = roi;
      const SegmentationSummary& seg = cam.segmenter.Evolve(*images[c], cam.phi0, roi, &cam.phi);
      cam.result.segmentation_energy = seg.energy;
      cam.result.segmentation_update = seg.mean_abs_update;
      cam.result.band_pixels = seg.band_pixels;
      const auto d = Clock::now();
      cam.result.matching = cam.matcher.Match(cam.view.contour(), cam.phi, camera, static_cast<int>(c),
                                              &cam.correspondences);
      ScoreSupport(cam.segmenter, *images[c], cam.matcher, options.matching.fit_tolerance, options,
                   &cam.result.matching);
      seconds[3 * c] = Seconds(a, b);
      seconds[3 * c + 1] = Seconds(b, d);
      seconds[3 * c + 2] = Seconds(d, Clock::now());
    }, parallel);
    // Wall time of the parallel part, split by the stages' shares of the summed thread time.
    const double wall = Seconds(t0, Clock::now());
    double sum[3] = {0, 0, 0};
    for (size_t c = 0; c < cameras.size(); ++c) {
      for (int k = 0; k < 3; ++k) sum[k] += seconds[3 * c + k];
    }
    const double total = sum[0] + sum[1] + sum[2];
    if (total > 0.0) {
      timing->render += wall * sum[0] / total;
      timing->segmentation += wall * sum[1] / total;
      timing->matching += wall * sum[2] / total;
    }
  }

  // Gathers the usable cameras' correspondences into all_correspondences.
  int GatherCorrespondences(std::span<const ImageU8* const> images) {
    all_correspondences.clear();
    int used = 0;
    for (size_t c = 0; c < cameras.size(); ++c) {
      CameraState& cam = *cameras[c];
      CameraFrameResult& r = cam.result;
      r.has_image = images[c] != nullptr;
      r.used = false;
      if (!r.has_image) {
        r.note = "no image this frame";
        continue;
      }
      if (cam.view.roi().empty()) {
        r.note = "the model is outside the image";
        continue;
      }
      if (r.matching.support() < options.min_support) {
        r.note = "the image does not support its contour (" +
                 std::to_string(static_cast<int>(std::lround(100 * r.matching.support()))) +
                 "% of the matches, fewer than " + std::to_string(static_cast<int>(std::lround(100 * options.min_support))) +
                 "%)";
        continue;
      }
      if (static_cast<int>(cam.correspondences.size()) < options.min_matches) {
        r.note = "only " + std::to_string(cam.correspondences.size()) + " correspondences (fewer than " +
                 std::to_string(options.min_matches) + ")";
        continue;
      }
      r.note.clear();
      r.used = true;
      ++used;
      all_correspondences.insert(all_correspondences.end(), cam.correspondences.begin(), cam.correspondences.end());
    }
    return used;
  }

  // Confidence of `pose` against the current Phi of every camera with an image (per camera into
  // *per_camera when given). Draws the model at `pose`.
  // Also the pose's edge support into *edge_support when given: the share of the model's contour
  // points (every camera with an image) whose edge the image's data term supports at the model's own
  // contour, not at Phi's (Phi follows the model, so only the image can tell two poses apart).
  double Confidence(const LegPose& pose, std::span<const ImageU8* const> images, std::vector<double>* per_camera,
                    double* edge_support = nullptr) {
    UpdateKinematics(model, pose, &state);
    PoseMeshInto(model, state, &posed_mesh);
    check_confidence.assign(cameras.size(), 0.0);
    check_points.assign(cameras.size(), 0);
    check_supported.assign(cameras.size(), 0);
    ParallelFor(0, static_cast<int64_t>(cameras.size()), [&](int64_t c) {
      CameraState& cam = *cameras[c];
      if (images[c] == nullptr) return;
      cam.view.Render(model, posed_mesh, state.world_from_segment(0), rig.cameras[c]);
      cam.scratch.clear();
      MatchingSummary s = cam.check_matcher.Match(cam.view.contour(), cam.phi, rig.cameras[c],
                                                  static_cast<int>(c), &cam.scratch);
      ScoreSupport(cam.segmenter, *images[c], cam.check_matcher, options.matching.fit_tolerance, options, &s);
      check_confidence[c] = s.confidence();
      check_points[c] = s.model_points;
      if (edge_support != nullptr) check_supported[c] = CountEdgeSupport(cam, *images[c]);
    }, parallel);
    if (edge_support != nullptr) {
      int supported = 0, offered = 0;
      for (size_t c = 0; c < cameras.size(); ++c) {
        supported += check_supported[c];
        if (images[c] != nullptr) offered += check_points[c];
      }
      *edge_support = offered > 0 ? double(supported) / offered : 0.0;
    }
    if (per_camera != nullptr) *per_camera = check_confidence;
    double fit = 0.0;
    int points = 0;
    for (size_t c = 0; c < cameras.size(); ++c) {
      if (!cameras[c]->result.used) continue;  // the overall figure is over the cameras trusted
      fit += check_confidence[c] * check_points[c];
      points += check_points[c];
    }
    return points > 0 ? fit / points : 0.0;
  }

  // Model contour points of the camera's current view whose edge the data term supports.
  int CountEdgeSupport(const CameraState& cam, const ImageU8& image) const {
    int supported = 0;
    for (const ModelContourPoint& p : cam.view.contour()) {
      if (EdgeSupported(cam.segmenter, image, p.pixel, p.normal, options)) ++supported;
    }
    return supported;
  }

  LegPose Predict() const {
    if (!options.constant_velocity || !has_previous) return last;
    LegPose p;
    const Rigid3d step = last.world_from_pelvis * previous.world_from_pelvis.Inverse();
    p.world_from_pelvis = step * last.world_from_pelvis;
    p.angles = model.ClampToLimits(2.0 * last.angles - previous.angles);
    return p;
  }

  // The alternation of segmentation and pose update from `pose` (the header), into *result's pose,
  // rounds, settle, solve and timing; the cameras' results are those of the last round.
  void RunRounds(LegPose pose, std::span<const ImageU8* const> images, FrameResult* result) {
    for (auto& cam : cameras) cam->result = CameraFrameResult{};
    for (int round = 0; round < options.max_rounds; ++round) {
      UpdateKinematics(model, pose, &state);
      RunViews(images, round == 0, &result->timing);
      result->cameras_used = GatherCorrespondences(images);
      result->rounds = round + 1;
      if (result->cameras_used == 0) break;
      const auto s = Clock::now();
      const LegPose before = pose;
      result->solve = solver.Solve(all_correspondences, options.use_prior ? prior : nullptr, &pose);
      result->timing.solve += Seconds(s, Clock::now());
      result->solver_iterations += result->solve.iterations;
      result->correspondences = result->solve.num_correspondences;
      double angle = 0.0, translation = 0.0;
      PoseChange(before, pose, &angle, &translation);
      if (angle < options.settle_angle && translation < options.settle_translation) {
        result->settled = true;
        break;
      }
    }
    result->pose = pose;
  }

  // Trusted frames a running level needs before it is checked (the header).
  int LevelCheckedFrom() const { return std::max(2, options.energy_window / 2); }

  // The cameras' energy against their running levels (the header): marks the distrusted cameras,
  // updates the levels from the trusted ones, returns how many were distrusted.
  int CheckEnergyLevels() {
    int distrusted = 0;
    const int check_from = LevelCheckedFrom();
    for (auto& cam_ptr : cameras) {
      CameraState& cam = *cam_ptr;
      CameraFrameResult& r = cam.result;
      if (!r.has_image) continue;
      const double energy = r.band_pixels > 0 ? r.segmentation_energy / r.band_pixels : 0.0;
      r.energy_ratio = 1.0;
      if (options.energy_drop > 0.0 && cam.level_frames >= check_from && cam.energy_level < 0.0 &&
          std::isfinite(energy)) {
        r.energy_ratio = energy / cam.energy_level;
      }
      if (!r.used) {
        r.distrusted = true;
      } else if (r.energy_ratio < options.energy_drop) {
        r.distrusted = true;
        r.note = "its segmentation energy is at " + std::to_string(static_cast<int>(std::lround(100 * r.energy_ratio))) +
                 "% of its running level (under " +
                 std::to_string(static_cast<int>(std::lround(100 * options.energy_drop))) + "%)";
      } else if (std::isfinite(energy)) {
        UpdateLevel(energy, options.energy_window, &cam.energy_level, &cam.level_frames);
      }
      distrusted += r.distrusted;
    }
    return distrusted;
  }

  FrameResult Track(std::span<const ImageU8* const> images);

  const LegModel& model;
  const Rig& rig;
  const ParzenPrior* prior;
  TrackerOptions options;
  ParallelOptions parallel;
  PoseSolver solver;
  LegState state;
  TriMesh posed_mesh;
  std::vector<std::unique_ptr<CameraState>> cameras;
  std::vector<Correspondence> all_correspondences;
  std::vector<double> view_seconds, check_confidence, confidences;
  std::vector<int> check_points, check_supported;
  LegPose last, previous;
  bool has_previous = false;
  // The checks' state (Tracker::CheckState): frames since the last swap re-track (-1: none yet),
  // the edge support's running level.
  int frames_since_recheck = -1;
  double support_level = 0.0;
  int support_frames = 0;
};

FrameResult Tracker::Impl::Track(std::span<const ImageU8* const> images) {
  const auto start = Clock::now();
  FrameResult result;
  const LegPose predicted = Predict();
  RunRounds(predicted, images, &result);
  const auto r = Clock::now();
  if (options.check_swap) Confidence(SwapLegs(result.pose), images, nullptr, &result.swap_edge_support);
  // Last at the result's pose: the views stay there (overlays).
  result.confidence = Confidence(result.pose, images, &confidences, &result.edge_support);
  result.swap_suspected = options.check_swap && result.swap_edge_support > result.edge_support + options.swap_margin;
  result.timing.render += Seconds(r, Clock::now());
  const int check_from = LevelCheckedFrom();
  const bool recheck =
      options.check_swap &&
      (result.swap_suspected || frames_since_recheck < 0 ||
       (options.swap_recheck_every > 0 && frames_since_recheck + 1 >= options.swap_recheck_every) ||
       (support_frames >= check_from && frames_since_recheck + 1 >= check_from &&
        result.edge_support < options.swap_support_drop * support_level));
  ++frames_since_recheck;
  if (recheck) {
    frames_since_recheck = 0;
    result.swap_rechecked = true;
    // Tracked again from the legs exchanged; kept when the image supports it better (the header).
    // (A few frames of a run: the copies below allocate.)
    std::vector<CameraFrameResult> kept_cameras;
    for (const auto& cam : cameras) kept_cameras.push_back(cam->result);
    FrameResult swapped;
    // From the prediction with the legs exchanged: a swap carried in from earlier frames is undone
    // there, before this frame's rounds turned the pelvis to make the wrong legs fit.
    RunRounds(SwapLegs(predicted), images, &swapped);
    const auto q = Clock::now();
    std::vector<double> swapped_confidences;
    swapped.confidence = Confidence(swapped.pose, images, &swapped_confidences, &swapped.edge_support);
    swapped.timing.render += Seconds(q, Clock::now());
    const double margin = result.swap_suspected ? 0.0 : options.swap_margin;
    const bool better = swapped.cameras_used > 0 && swapped.edge_support > result.edge_support + margin;
    if (better && options.correct_swap) {
      swapped.swap_suspected = true;
      swapped.swap_rechecked = true;
      swapped.swap_corrected = true;
      swapped.swap_edge_support = result.edge_support;
      swapped.timing = Add(result.timing, swapped.timing);
      result = std::move(swapped);
      confidences = std::move(swapped_confidences);
    } else {
      if (better) {  // flagged, left (correct_swap off)
        result.swap_suspected = true;
        result.swap_edge_support = swapped.edge_support;
      }
      // The views, Phi and matches back at the kept pose (one round, no solve), its results kept.
      result.timing = Add(result.timing, swapped.timing);
      UpdateKinematics(model, result.pose, &state);
      RunViews(images, true, &result.timing);
      for (size_t c = 0; c < cameras.size(); ++c) cameras[c]->result = kept_cameras[c];
      result.confidence = Confidence(result.pose, images, &confidences, nullptr);
    }
  }
  if (result.cameras_used > 0) UpdateLevel(result.edge_support, options.energy_window, &support_level, &support_frames);
  for (size_t c = 0; c < cameras.size(); ++c) cameras[c]->result.confidence = confidences[c];
  result.distrusted_cameras = CheckEnergyLevels();
  int with_image = 0;
  for (const auto& cam : cameras) with_image += cam->result.has_image;
  result.lost = result.cameras_used == 0 || result.confidence < options.lost_confidence ||
                (with_image > 0 && result.distrusted_cameras >= std::min(options.lost_cameras, with_image));
  result.cameras.reserve(cameras.size());  // the frame's one allocation
  for (size_t c = 0; c < cameras.size(); ++c) result.cameras.push_back(cameras[c]->result);
  // A frame that used no camera holds the pose: extrapolating a guess from a guess runs away (the
  // pelvis without bound once every camera is out for a while). Nor is a velocity taken across a
  // corrected swap.
  previous = last;
  has_previous = result.cameras_used > 0 && !result.swap_corrected;
  last = result.pose;
  result.timing.total = Seconds(start, Clock::now());
  return result;
}

Tracker::Tracker(const LegModel& model, const Rig& rig, const ParzenPrior* prior, const TrackerOptions& options) {
  options.Validate();
  if (options.use_prior && prior == nullptr) {
    ThrowInputError("TrackerOptions.use_prior = true", "no prior was given", "Give a prior or turn use_prior off");
  }
  impl_ = std::make_unique<Impl>(model, rig, prior, options);
}
Tracker::~Tracker() = default;

void Tracker::SetPelvisReference(const LegPose& pose) {
  // Level: tilt and list 0 whatever the pose's heading (the identity's lean).
  impl_->solver.SetPelvisReference(impl_->options.pelvis_level ? Rigid3d::Identity() : pose.world_from_pelvis);
}

void Tracker::Reset(const LegPose& pose) {
  SetPelvisReference(pose);
  impl_->frames_since_recheck = -1;
  impl_->support_level = 0.0;
  impl_->support_frames = 0;
  for (auto& cam : impl_->cameras) {
    cam->energy_level = 0.0;
    cam->level_frames = 0;
  }
  impl_->last = pose;
  impl_->previous = pose;
  impl_->has_previous = false;
}

std::vector<double> Tracker::CheckState() const {
  std::vector<double> out = {double(impl_->frames_since_recheck), impl_->support_level, double(impl_->support_frames)};
  for (const auto& cam : impl_->cameras) out.insert(out.end(), {cam->energy_level, double(cam->level_frames)});
  return out;
}

std::vector<std::string> Tracker::CheckStateNames() const {
  std::vector<std::string> out = {"frames_since_swap_recheck", "edge_support_level", "edge_support_frames"};
  for (size_t c = 0; c < impl_->cameras.size(); ++c) {
    out.push_back("camera" + std::to_string(c) + "_energy_level");
    out.push_back("camera" + std::to_string(c) + "_energy_frames");
  }
  return out;
}

void Tracker::RestoreCheckState(std::span<const double> state) {
  const size_t expected = 3 + 2 * impl_->cameras.size();
  if (state.size() != expected) {
    ThrowInputError("Tracker::RestoreCheckState", "got " + CountOf(static_cast<int>(state.size()), "value") +
                                                      ", expected " + std::to_string(expected));
  }
  impl_->frames_since_recheck = static_cast<int>(state[0]);
  impl_->support_level = state[1];
  impl_->support_frames = static_cast<int>(state[2]);
  for (size_t c = 0; c < impl_->cameras.size(); ++c) {
    impl_->cameras[c]->energy_level = state[3 + 2 * c];
    impl_->cameras[c]->level_frames = static_cast<int>(state[4 + 2 * c]);
  }
}

void Tracker::Continue(const LegPose& previous, const LegPose& last) {
  impl_->previous = previous;
  impl_->last = last;
  impl_->has_previous = true;
}

FrameResult Tracker::Track(std::span<const ImageU8* const> images) {
  if (images.size() != impl_->cameras.size()) {
    ThrowInputError("Tracker::Track", "got " + std::to_string(images.size()) + " images for " +
                                          std::to_string(impl_->cameras.size()) + " cameras");
  }
  return impl_->Track(images);
}

const ModelView& Tracker::view(int camera) const { return impl_->cameras[camera]->view; }
const ImageF& Tracker::phi(int camera) const { return impl_->cameras[camera]->phi; }
const std::vector<Eigen::Vector2d>& Tracker::matched_pixels(int camera) const {
  return impl_->cameras[camera]->matcher.matched_pixels();
}

}  // namespace legtrack
