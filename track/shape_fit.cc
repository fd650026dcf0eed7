#include "track/shape_fit.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <sstream>

#include "core/cv_view.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/parallel.h"
#include "core/text.h"
#include "model/kinematics.h"
#include "track/pose_solver.h"

namespace legtrack {
namespace {

// One frame seen by one camera: its view, Phi and correspondences.
struct View {
  explicit View(const ShapeFitOptions& o) : view(o.model_view), segmenter(o.segmentation), matcher(o.matching) {}
  ModelView view;
  LevelSetSegmenter segmenter;
  ContourMatcher matcher;
  ImageF phi0, phi;
  PixelRect valid;  // where phi has been evolved
  bool evolved = false;
  std::vector<Correspondence> correspondences;
  bool used = false;
};

// The share of the matcher's last matches whose edge the image's data term supports (the tracker's
// test, track/segmentation.h EdgeSupported).
double Support(const View& v, const ImageU8& image, const ShapeFitOptions& o) {
  const auto& pixels = v.matcher.matched_pixels();
  const auto& normals = v.matcher.matched_normals();
  if (pixels.empty()) return 0.0;
  int supported = 0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    supported += EdgeSupported(v.segmenter, image, pixels[i], normals[i], o.support_threshold, o.support_offset);
  }
  return double(supported) / static_cast<double>(pixels.size());
}

// The model silhouette against {Phi > 0} in the view's roi.
double ViewIoU(const View& v) {
  const PixelRect& r = v.view.roi();
  if (r.empty() || !v.evolved) return 0.0;
  const cv::Rect rect(r.x0, r.y0, r.x1 - r.x0, r.y1 - r.y0);
  const cv::Mat model = CvView(v.view.mask())(rect) > 0;
  const cv::Mat image = CvView(v.phi)(rect) > 0.0f;
  const int both = cv::countNonZero(model & image);
  const int either = cv::countNonZero(model | image);
  return either > 0 ? double(both) / either : 0.0;
}

// The partner of a right/left shape parameter ("thigh_r.length" <-> "thigh_l.length"), or -1.
int MirrorParameter(const std::vector<std::string>& names, int i) {
  const std::string& n = names[i];
  const size_t dot = n.find('.');
  if (dot < 2 || dot == std::string::npos || n[dot - 2] != '_' || n[dot - 1] != 'r') return -1;
  std::string other = n;
  other[dot - 1] = 'l';
  const auto it = std::find(names.begin(), names.end(), other);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

class ShapeFitter {
 public:
  ShapeFitter(const LegModel& model, const Rig& rig, std::span<const ShapeFitFrame> frames, const ShapeFitOptions& o)
      : model_(model), rig_(rig), frames_(frames), o_(o), num_cameras_(static_cast<int>(rig.cameras.size())),
        num_shape_(model.num_shape_parameters()) {
    parallel_.num_threads = o.num_threads;
    for (size_t f = 0; f < frames.size(); ++f) {
      poses_.push_back(frames[f].pose);
      states_.emplace_back(model);
      meshes_.emplace_back();
      for (int c = 0; c < num_cameras_; ++c) views_.push_back(std::make_unique<View>(o));
    }
    shape_ = model.reference_shape();
    start_ = shape_;
    for (int i = 0; i < num_shape_; ++i) {
      const int j = MirrorParameter(model.shape_parameter_names(), i);
      if (j >= 0) pairs_.emplace_back(i, j);
      const std::string& name = model.shape_parameter_names()[i];
      is_length_.push_back(name.size() > 7 && name.compare(name.size() - 7, 7, ".length") == 0);
      (is_length_.back() ? lengths_ : girths_).push_back(i);
    }
  }

  ShapeFitSummary Run();

 private:
  View& view(size_t f, int c) { return *views_[f * num_cameras_ + c]; }
  int num_frames() const { return static_cast<int>(frames_.size()); }

  // Draws every frame at its pose and the current shape, evolves Phi and matches; returns the count.
  int RunViews() {
    for (int f = 0; f < num_frames(); ++f) {
      UpdateKinematics(model_, poses_[f], shape_, &states_[f]);
      PoseMeshInto(model_, states_[f], &meshes_[f]);
    }
    ParallelFor(0, static_cast<int64_t>(views_.size()), [&](int64_t i) {
      const int f = static_cast<int>(i / num_cameras_), c = static_cast<int>(i % num_cameras_);
      View& v = *views_[i];
      v.correspondences.clear();
      v.used = false;
      const ImageU8* image = frames_[f].images[c];
      if (image == nullptr) return;
      const Camera& camera = rig_.cameras[c];
      v.view.Render(model_, meshes_[f], states_[f].world_from_segment(0), camera);
      const PixelRect& roi = v.view.roi();
      if (roi.empty()) return;
      v.segmenter.ShapeFromMask(v.view.mask(), roi, &v.phi0);
      v.phi.Reshape(camera.width, camera.height, 1);
      FillNewRoi(v.phi0, roi, v.evolved ? v.valid : PixelRect{}, &v.phi);
      v.valid = roi;
      v.evolved = true;
      v.segmenter.Evolve(*image, v.phi0, roi, &v.phi);
      v.matcher.Match(v.view.contour(), v.phi, camera, c, &v.correspondences);
      v.used = static_cast<int>(v.correspondences.size()) >= o_.min_matches &&
               Support(v, *image, o_) >= o_.min_support;
    }, parallel_);
    int n = 0;
    for (const auto& v : views_) n += v->used ? static_cast<int>(v->correspondences.size()) : 0;
    return n;
  }

  // One Gauss-Newton step over every frame's pose and the shape; returns the RMS distance (m) at
  // the linearisation and the step's largest changes.
  double Step(int n, double* shape_change, double* angle_change, double* translation_change);
  void ApplyStep(const Eigen::VectorXd& delta, double* shape_change, double* angle_change, double* translation_change);

  const LegModel& model_;
  const Rig& rig_;
  std::span<const ShapeFitFrame> frames_;
  ShapeFitOptions o_;
  int num_cameras_, num_shape_;
  ParallelOptions parallel_;
  std::vector<LegPose> poses_;
  std::vector<LegState> states_;
  std::vector<TriMesh> meshes_;
  std::vector<std::unique_ptr<View>> views_;
  Eigen::VectorXd shape_, start_;
  std::vector<std::pair<int, int>> pairs_;
  std::vector<bool> is_length_;
  std::vector<int> lengths_, girths_;
};

double ShapeFitter::Step(int n, double* shape_change, double* angle_change, double* translation_change) {
  const int F = num_frames();
  const int cols = kNumPoseParameters * F + num_shape_;
  const int rows = 3 * n + 2 * num_shape_ + static_cast<int>(pairs_.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, cols);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(rows);
  Eigen::MatrixXd J_shape(6, num_shape_);
  std::array<Eigen::Vector3d, 2> points;
  std::array<PointPoseJacobian, 2> J_pose;
  double sum = 0.0;
  int row = 0;
  for (int f = 0; f < F; ++f) {
    UpdateKinematics(model_, poses_[f], shape_, &states_[f]);
    for (int c = 0; c < num_cameras_; ++c) {
      const View& v = view(f, c);
      if (!v.used) continue;
      for (const Correspondence& k : v.correspondences) {
        const std::array<int, 2> ids = {k.vertex_a, k.vertex_b};
        LinearizeVertices(model_, states_[f], ids, RootJacobian::kWorldTwist, points, J_pose);
        ShapeJacobianVertices(model_, states_[f], ids, J_shape);
        const double t = k.edge_parameter, w = std::sqrt(std::max(0.0, k.weight));
        const Eigen::Vector3d X = (1 - t) * points[0] + t * points[1];
        const Eigen::Matrix3d H = -w * Hat(k.line_in_world.direction);
        A.block(row, kNumPoseParameters * f, 3, kNumPoseParameters) = H * ((1 - t) * J_pose[0] + t * J_pose[1]);
        A.block(row, kNumPoseParameters * F, 3, num_shape_) =
            H * ((1 - t) * J_shape.topRows<3>() + t * J_shape.bottomRows<3>());
        const Eigen::Vector3d r = k.line_in_world.Residual(X);
        b.segment<3>(row) = -w * r;
        sum += r.squaredNorm();
        row += 3;
      }
    }
  }
  const double scale = std::sqrt(static_cast<double>(n));
  for (int i = 0; i < num_shape_; ++i, ++row) {
    const bool pelvis = model_.shape_parameter_names()[i].rfind("pelvis.", 0) == 0;
    const double w = (pelvis ? o_.pelvis_start_weight : o_.start_weight) * scale / start_[i];
    A(row, kNumPoseParameters * F + i) = w;
    b(row) = w * (start_[i] - shape_[i]);
  }
  for (int i = 0; i < num_shape_; ++i, ++row) {
    // The pelvis's girth follows the others' at the lengths' weight: its silhouette is not its own.
    const bool pelvis = model_.shape_parameter_names()[i].rfind("pelvis.", 0) == 0;
    const double w = (is_length_[i] || pelvis ? o_.proportion_weight : o_.girth_proportion_weight) * scale;
    const std::vector<int>& group = is_length_[i] ? lengths_ : girths_;
    double mean = 0.0;
    for (int j : group) mean += shape_[j] / start_[j] - 1.0;
    mean /= static_cast<double>(group.size());
    for (int j : group) A(row, kNumPoseParameters * F + j) = -w / (group.size() * start_[j]);
    A(row, kNumPoseParameters * F + i) += w / start_[i];
    b(row) = -w * (shape_[i] / start_[i] - 1.0 - mean);
  }
  for (const auto& [i, j] : pairs_) {
    const double w = o_.symmetry_weight * scale * 2.0 / (start_[i] + start_[j]);
    A(row, kNumPoseParameters * F + i) = w;
    A(row, kNumPoseParameters * F + j) = -w;
    b(row) = w * (shape_[j] - shape_[i]);
    ++row;
  }
  const Eigen::VectorXd delta = A.completeOrthogonalDecomposition().solve(b);
  ApplyStep(delta, shape_change, angle_change, translation_change);
  return std::sqrt(sum / std::max(1, n));
}

void ShapeFitter::ApplyStep(const Eigen::VectorXd& delta, double* shape_change, double* angle_change,
                            double* translation_change) {
  const int F = num_frames();
  Eigen::VectorXd ds = delta.tail(num_shape_);
  const double largest = ds.cwiseAbs().maxCoeff();
  if (largest > o_.max_shape_step) ds *= o_.max_shape_step / largest;
  const Eigen::VectorXd before = shape_;
  for (int i = 0; i < num_shape_; ++i) {
    const double lo = start_[i] * (1.0 - o_.max_relative_change), hi = start_[i] * (1.0 + o_.max_relative_change);
    shape_[i] = std::clamp(shape_[i] + ds[i], lo, hi);
  }
  *shape_change = (shape_ - before).cwiseAbs().maxCoeff();
  *angle_change = 0.0;
  *translation_change = 0.0;
  for (int f = 0; f < F; ++f) {
    PoseParameters d = delta.segment<kNumPoseParameters>(kNumPoseParameters * f);
    const double a = std::max(d.head<3>().norm(), d.tail<kNumJoints>().cwiseAbs().maxCoeff());
    if (a > o_.max_angle_step) d *= o_.max_angle_step / a;
    const double tr = d.segment<3>(3).norm();
    if (tr > o_.max_translation_step) d *= o_.max_translation_step / tr;
    LegPose p = ApplyPoseStep(poses_[f], d);
    p.angles = model_.ClampToLimits(p.angles);
    const Eigen::Matrix3d turn = p.world_from_pelvis.rotation * poses_[f].world_from_pelvis.rotation.transpose();
    *angle_change = std::max({*angle_change, (p.angles - poses_[f].angles).cwiseAbs().maxCoeff(), LogSO3(turn).norm()});
    *translation_change = std::max(*translation_change,
                                   (p.world_from_pelvis.translation - poses_[f].world_from_pelvis.translation).norm());
    poses_[f] = p;
  }
}

ShapeFitSummary ShapeFitter::Run() {
  ShapeFitSummary s;
  s.parameter_names = model_.shape_parameter_names();
  s.start_shape = start_;
  for (int round = 0; round < o_.max_rounds; ++round) {
    const int n = RunViews();
    if (round == 0) {
      if (n == 0) {
        ThrowInputError("shape fit, first round",
                        "no camera of any of the " + CountOf(num_frames(), "frame") + " gives " +
                            std::to_string(o_.min_matches) + " contour correspondences",
                        "check that the frames' poses put the model over the person in the images (the first "
                        "pose search, track/first_pose.h) and that the images are the rig's cameras in order");
      }
      for (int c = 0; c < num_cameras_; ++c) s.iou_before.push_back(ViewIoU(view(0, c)));
    }
    if (n == 0) {
      s.warnings.push_back("round " + std::to_string(round + 1) + ": no camera gave enough correspondences; stopped");
      break;
    }
    double shape_change = 0.0, angle = 0.0, translation = 0.0;
    for (int it = 0; it < o_.iterations_per_round; ++it) {
      double sc = 0.0, a = 0.0, t = 0.0;
      const double rms = Step(n, &sc, &a, &t);
      if (it == 0) s.round_rms.push_back(rms);
      shape_change = std::max(shape_change, sc);
      angle = std::max(angle, a);
      translation = std::max(translation, t);
    }
    s.round_correspondences.push_back(n);
    s.rounds = round + 1;
    if (shape_change < o_.settle_shape && angle < o_.settle_angle && translation < o_.settle_translation) {
      s.settled = true;
      break;
    }
  }
  RunViews();  // the final shape drawn, Phi evolved toward it: the IoU after
  for (int c = 0; c < num_cameras_; ++c) s.iou_after.push_back(ViewIoU(view(0, c)));
  s.shape = shape_;
  s.poses = poses_;
  s.frames_left_out.assign(num_cameras_, 0);
  for (int c = 0; c < num_cameras_; ++c) {
    for (int f = 0; f < num_frames(); ++f) {
      if (frames_[f].images[c] != nullptr && !view(f, c).used) ++s.frames_left_out[c];
    }
    if (s.frames_left_out[c] > 0) {
      s.warnings.push_back("camera '" + rig_.cameras[c].name + "': " + CountOf(s.frames_left_out[c], "frame") +
                           " of " + std::to_string(num_frames()) +
                           " left out (too few contour matches, or the image does not support them: is the "
                           "person in its view?)");
    }
  }
  for (int i = 0; i < num_shape_; ++i) {
    const double rel = std::abs(shape_[i] / start_[i] - 1.0);
    if (rel > o_.max_relative_change * (1.0 - 1e-9)) ++s.parameters_at_bounds;
  }
  if (s.parameters_at_bounds > 0) {
    s.warnings.push_back(CountOf(s.parameters_at_bounds, "shape parameter") + " at the bound of " +
                         FormatFixed(100 * o_.max_relative_change, 0) + "% from the start");
  }
  if (!s.settled) s.warnings.push_back("not settled after " + CountOf(s.rounds, "round"));
  return s;
}

void CheckFrames(const LegModel& model, const Rig& rig, std::span<const ShapeFitFrame> frames) {
  if (model.num_shape_parameters() == 0) {
    ThrowInputError("shape fit: model '" + model.name() + "'", "has no shape parameters (no segment has a scaling)",
                    "use a generated or fitted subject model (legtrack-model generic)");
  }
  if (frames.empty()) {
    ThrowInputError("shape fit", "no frames given", "pass at least one frame with its pose and images");
  }
  const size_t cameras = rig.cameras.size();
  for (size_t f = 0; f < frames.size(); ++f) {
    const std::string where = "shape fit, frame " + std::to_string(f);
    if (frames[f].images.size() != cameras) {
      ThrowInputError(where, "has " + CountOf(frames[f].images.size(), "image") + ", the rig " +
                                 CountOf(cameras, "camera"),
                      "give one image pointer per rig camera, in rig order (null for a camera without one)");
    }
    for (size_t c = 0; c < cameras; ++c) {
      const ImageU8* im = frames[f].images[c];
      const Camera& cam = rig.cameras[c];
      if (im != nullptr && (im->width != cam.width || im->height != cam.height)) {
        ThrowInputError(where + ", camera '" + cam.name + "'",
                        "image is " + std::to_string(im->width) + "x" + std::to_string(im->height) +
                            ", the rig says " + std::to_string(cam.width) + "x" + std::to_string(cam.height),
                        "use the rig calibrated for these images");
      }
    }
  }
}

}  // namespace

void VisitFields(ShapeFitOptions& o, OptionVisitor& v) {
  v.Field({"max_rounds", "Alternations of segmentation and shape-and-pose update", kNoFlag}, &o.max_rounds);
  v.Field({"iterations_per_round", "Gauss-Newton iterations per round", kNoFlag}, &o.iterations_per_round);
  v.Field({"settle_shape", "Settled below this largest shape change per round, m", kNoFlag}, &o.settle_shape);
  v.Field({"settle_angle", "... and this largest pose rotation change, rad", kNoFlag}, &o.settle_angle);
  v.Field({"settle_translation", "... and this pelvis translation change, m", kNoFlag}, &o.settle_translation);
  v.Field({"start_weight", "Weight holding each shape parameter to its start, m per relative change"},
          &o.start_weight);
  v.Field({"pelvis_start_weight", "The same for the pelvis's parameters", kNoFlag}, &o.pelvis_start_weight);
  v.Field({"proportion_weight", "Weight holding the lengths' (and the pelvis girth's) proportions to the start's"}, &o.proportion_weight);
  v.Field({"girth_proportion_weight", "Weight holding the leg girths' proportions to the start's"},
          &o.girth_proportion_weight);
  v.Field({"symmetry_weight", "Weight holding right and left parameters equal, m per relative difference"},
          &o.symmetry_weight);
  v.Field({"max_relative_change", "Largest relative change of a shape parameter from its start"},
          &o.max_relative_change);
  v.Field({"max_shape_step", "Largest shape change per iteration, m", kNoFlag}, &o.max_shape_step);
  v.Field({"max_angle_step", "Largest pose rotation change per iteration, rad", kNoFlag}, &o.max_angle_step);
  v.Field({"max_translation_step", "Largest pelvis translation per iteration, m", kNoFlag}, &o.max_translation_step);
  v.Field({"min_matches", "Fewest correspondences for a camera view to count", kNoFlag}, &o.min_matches);
  v.Field({"min_support", "Least share of a view's matches the image must support for it to count", kNoFlag},
          &o.min_support);
  v.Field({"support_threshold", "Data term a supported edge must exceed each side", kNoFlag}, &o.support_threshold);
  v.Field({"support_offset", "Distance of the support samples from the edge, px at 480 rows", kNoFlag},
          &o.support_offset);
  v.Field({"num_threads", "Threads over the views (0: all cores)", kNoFlag}, &o.num_threads);
  v.Section({"segmentation", "Level-set segmentation (section 2.2)", kNoFlag}, [&] { VisitFields(o.segmentation, v); });
  v.Section({"model_view", "The projected model", kNoFlag}, [&] { VisitFields(o.model_view, v); });
  v.Section({"matching", "Contour correspondences", kNoFlag}, [&] { VisitFields(o.matching, v); });
}

void ShapeFitOptions::Validate() const {
  auto fail = [](const char* field, const auto& value, const char* rule) {
    std::ostringstream where;
    where << "ShapeFitOptions." << field << " = " << value;
    ThrowInputError(where.str(), rule);
  };
  auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  auto non_negative = [](double x) { return x >= 0.0 && std::isfinite(x); };
  segmentation.Validate();
  model_view.Validate();
  matching.Validate();
  if (max_rounds < 1) fail("max_rounds", max_rounds, "must be >= 1");
  if (iterations_per_round < 1) fail("iterations_per_round", iterations_per_round, "must be >= 1");
  if (!positive(settle_shape)) fail("settle_shape", settle_shape, "must be a finite number > 0 (m)");
  if (!positive(settle_angle)) fail("settle_angle", settle_angle, "must be a finite number > 0 (rad)");
  if (!positive(settle_translation)) fail("settle_translation", settle_translation, "must be a finite number > 0 (m)");
  if (!non_negative(start_weight)) fail("start_weight", start_weight, "must be a finite number >= 0");
  if (!non_negative(pelvis_start_weight)) {
    fail("pelvis_start_weight", pelvis_start_weight, "must be a finite number >= 0");
  }
  if (!non_negative(proportion_weight)) fail("proportion_weight", proportion_weight, "must be a finite number >= 0");
  if (!non_negative(girth_proportion_weight)) {
    fail("girth_proportion_weight", girth_proportion_weight, "must be a finite number >= 0");
  }
  if (!non_negative(symmetry_weight)) fail("symmetry_weight", symmetry_weight, "must be a finite number >= 0");
  if (!(max_relative_change > 0.0 && max_relative_change < 1.0)) {
    fail("max_relative_change", max_relative_change, "must be in (0, 1)");
  }
  if (!positive(max_shape_step)) fail("max_shape_step", max_shape_step, "must be a finite number > 0 (m)");
  if (!positive(max_angle_step)) fail("max_angle_step", max_angle_step, "must be a finite number > 0 (rad)");
  if (!positive(max_translation_step)) {
    fail("max_translation_step", max_translation_step, "must be a finite number > 0 (m)");
  }
  if (min_matches < 1) fail("min_matches", min_matches, "must be >= 1");
  if (!(min_support >= 0.0 && min_support <= 1.0)) fail("min_support", min_support, "must be in [0, 1]");
  if (!positive(support_threshold)) fail("support_threshold", support_threshold, "must be a finite number > 0");
  if (!positive(support_offset)) fail("support_offset", support_offset, "must be a finite number > 0 (px)");
  if (num_threads < 0) fail("num_threads", num_threads, "must be >= 0 (0: all cores)");
}

std::string ShapeFitSummary::BriefReport() const {
  std::ostringstream out;
  out << "shape fit: " << CountOf(rounds, "round") << (settled ? " (settled)" : " (not settled)");
  if (!round_rms.empty()) {
    out << ", rms " << FormatFixed(1000 * round_rms.front(), 2) << " -> " << FormatFixed(1000 * round_rms.back(), 2)
        << " mm";
  }
  if (!iou_before.empty() && !iou_after.empty()) {
    out << ", IoU min " << FormatFixed(*std::min_element(iou_before.begin(), iou_before.end()), 3) << " -> "
        << FormatFixed(*std::min_element(iou_after.begin(), iou_after.end()), 3);
  }
  if (shape.size() > 0 && shape.size() == start_shape.size()) {
    Eigen::Index i = 0;
    (shape.array() / start_shape.array() - 1.0).abs().maxCoeff(&i);
    out << ", largest change " << parameter_names[i] << " " << (shape[i] >= start_shape[i] ? "+" : "")
        << FormatFixed(100 * (shape[i] / start_shape[i] - 1.0), 1) << "%";
  }
  if (parameters_at_bounds > 0) out << ", " << CountOf(parameters_at_bounds, "parameter") << " at bounds";
  return out.str();
}

std::string ShapeFitSummary::ShapeTable() const {
  std::ostringstream out;
  for (Eigen::Index i = 0; i < shape.size() && i < start_shape.size(); ++i) {
    out << parameter_names[i] << ": " << FormatFixed(start_shape[i], 4) << " -> " << FormatFixed(shape[i], 4) << " m ("
        << (shape[i] >= start_shape[i] ? "+" : "") << FormatFixed(100 * (shape[i] / start_shape[i] - 1.0), 2)
        << "%)\n";
  }
  return out.str();
}

ShapeFitSummary FitShapeToImages(const LegModel& model, const Rig& rig, std::span<const ShapeFitFrame> frames,
                                 const ShapeFitOptions& options) {
  options.Validate();
  CheckFrames(model, rig, frames);
  ShapeFitter fitter(model, rig, frames, options);
  return fitter.Run();
}

}  // namespace legtrack
