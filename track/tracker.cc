#include "track/tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "core/error.h"
#include "core/option_fields.h"
#include "core/parallel.h"
#include "model/kinematics.h"
#include "prior/parzen_prior.h"

namespace legtrack {
namespace {

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// Copies phi0 into phi over the pixels of `roi` outside `valid` (the part of Phi not evolved yet).
void FillNewRoi(const ImageF& phi0, const PixelRect& roi, const PixelRect& valid, ImageF* phi) {
  for (int y = roi.y0; y < roi.y1; ++y) {
    const float* src = phi0.Pixel(0, y);
    float* dst = phi->Pixel(0, y);
    const bool row_valid = y >= valid.y0 && y < valid.y1;
    for (int x = roi.x0; x < roi.x1; ++x) {
      if (row_valid && x >= valid.x0 && x < valid.x1) continue;
      dst[x] = src[x];
    }
  }
}

// The rotation and translation change between two poses (rad, m).
void PoseChange(const LegPose& a, const LegPose& b, double* angle, double* translation) {
  const double root = LogSO3(b.world_from_pelvis.rotation * a.world_from_pelvis.rotation.transpose()).norm();
  *angle = std::max(root, (b.angles - a.angles).cwiseAbs().maxCoeff());
  *translation = (b.world_from_pelvis.translation - a.world_from_pelvis.translation).norm();
}

// Whether the image's data term supports an edge at `pixel` with outward normal `normal`: two samples a
// side (at support_offset and 1.5 px beyond, averaged: one noisy pixel does not decide), above
// support_threshold inside and below minus it outside.
// The support test's distances are in pixels at 480 image rows; larger images scale them with their
// height (as the segmentation's window is), smaller ones keep them (a pixel there is coarse already).
double SupportScale(const ImageU8& image) { return std::max(1.0, image.height / 480.0); }

bool EdgeSupported(const LevelSetSegmenter& segmenter, const ImageU8& image, const Eigen::Vector2d& pixel,
                   const Eigen::Vector2d& normal, const TrackerOptions& o) {
  auto at = [&](const Eigen::Vector2d& p) {
    const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
    if (x < 0 || y < 0 || x >= image.width || y >= image.height) return 0.0f;
    return segmenter.DataTermAt(image, x, y);
  };
  const double scale = SupportScale(image);
  const double a = o.support_offset * scale, b = (o.support_offset + 1.5) * scale;
  const float inside = 0.5f * (at(pixel - a * normal) + at(pixel - b * normal));
  const float outside = 0.5f * (at(pixel + a * normal) + at(pixel + b * normal));
  const float threshold = static_cast<float>(o.support_threshold);
  return inside > threshold && outside < -threshold;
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
};

FrameResult Tracker::Impl::Track(std::span<const ImageU8* const> images) {
  const auto start = Clock::now();
  FrameResult result;
  for (auto& cam : cameras) cam->result = CameraFrameResult{};
  LegPose pose = Predict();
  for (int round = 0; round < options.max_rounds; ++round) {
    UpdateKinematics(model, pose, &state);
    RunViews(images, round == 0, &result.timing);
    result.cameras_used = GatherCorrespondences(images);
    result.rounds = round + 1;
    if (result.cameras_used == 0) break;
    const auto s = Clock::now();
    const LegPose before = pose;
    result.solve = solver.Solve(all_correspondences, options.use_prior ? prior : nullptr, &pose);
    result.timing.solve += Seconds(s, Clock::now());
    result.solver_iterations += result.solve.iterations;
    result.correspondences = result.solve.num_correspondences;
    double angle = 0.0, translation = 0.0;
    PoseChange(before, pose, &angle, &translation);
    if (angle < options.settle_angle && translation < options.settle_translation) {
      result.settled = true;
      break;
    }
  }
  result.pose = pose;
  const auto r = Clock::now();
  if (options.check_swap) Confidence(SwapLegs(pose), images, nullptr, &result.swap_edge_support);
  // Last at the result's pose: the views stay there (overlays).
  result.confidence = Confidence(pose, images, &confidences, &result.edge_support);
  result.swap_suspected = options.check_swap && result.swap_edge_support > result.edge_support + options.swap_margin;
  result.timing.render += Seconds(r, Clock::now());
  result.lost = result.cameras_used == 0 || result.confidence < options.lost_confidence;
  result.cameras.reserve(cameras.size());  // the frame's one allocation
  for (size_t c = 0; c < cameras.size(); ++c) {
    cameras[c]->result.confidence = confidences[c];
    result.cameras.push_back(cameras[c]->result);
  }
  // A frame that used no camera holds the pose: extrapolating a guess from a guess runs away (the
  // pelvis without bound once every camera is out for a while).
  previous = last;
  has_previous = result.cameras_used > 0;
  last = pose;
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
  impl_->last = pose;
  impl_->previous = pose;
  impl_->has_previous = false;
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
