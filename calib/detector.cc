#include "calib/detector.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "calib/apriltag_family_internal.h"
#include "core/csv.h"
#include "core/error.h"

namespace legtrack::calib {
namespace {

// Library pixel centres are at (0.5, 0.5); OpenCV's at (0, 0).
constexpr double kLibraryToOpenCv = -0.5;

// Bilinear intensity at (x, y), OpenCV convention; false outside the image.
bool Sample(const GrayImage& image, double x, double y, double* value) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.width || y0 + 1 >= image.height) return false;
  const double fx = x - x0, fy = y - y0;
  *value = (1 - fy) * ((1 - fx) * image.at(x0, y0) + fx * image.at(x0 + 1, y0)) +
           fy * ((1 - fx) * image.at(x0, y0 + 1) + fx * image.at(x0 + 1, y0 + 1));
  return true;
}

// See CornerRefinement::kEdgeLines. Leaves the detection unchanged when an edge gives too few points.
void RefineByEdgeLines(const GrayImage& image, int width_at_border, double search_px, TagDetection* d) {
  double shortest = 1e300;
  for (int k = 0; k < 4; ++k) shortest = std::min(shortest, (d->corners[(k + 1) % 4] - d->corners[k]).norm());
  const double range = std::min(search_px, 0.4 * shortest / width_at_border);
  if (range < 1.0) return;  // tag too small to refine
  constexpr double kStep = 0.125;
  const int steps = static_cast<int>(std::floor(range / kStep));
  Eigen::Vector2d point[4], direction[4];
  for (int e = 0; e < 4; ++e) {
    const Eigen::Vector2d a = d->corners[e], b = d->corners[(e + 1) % 4];
    const Eigen::Vector2d along = (b - a).normalized();
    const Eigen::Vector2d normal(-along.y(), along.x());
    const double length = (b - a).norm();
    std::vector<Eigen::Vector2d> points;
    std::vector<double> profile(2 * steps + 1);
    for (double t = 0.15 * length; t <= 0.85 * length; t += 0.5) {
      const Eigen::Vector2d q = a + t * along;
      bool ok = true;
      double lo = 1e300, hi = -1e300;
      for (int i = -steps; ok && i <= steps; ++i) {
        const Eigen::Vector2d p = q + (i * kStep) * normal;
        ok = Sample(image, p.x(), p.y(), &profile[i + steps]);
        lo = std::min(lo, profile[i + steps]), hi = std::max(hi, profile[i + steps]);
      }
      if (!ok || hi - lo < 20) continue;
      // The mid-level crossing nearest to the current edge estimate.
      const double mid = 0.5 * (lo + hi);
      double best = 1e300;
      for (int i = 0; i + 1 < static_cast<int>(profile.size()); ++i) {
        const double u = profile[i] - mid, v = profile[i + 1] - mid;
        if ((u < 0) == (v < 0) || u == v) continue;
        const double offset = (i - steps + u / (u - v)) * kStep;
        if (std::abs(offset) < std::abs(best)) best = offset;
      }
      if (best < 1e299) points.push_back(q + best * normal);
    }
    if (points.size() < 4) return;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& p : points) mean += p;
    mean /= points.size();
    Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
    for (const auto& p : points) scatter += (p - mean) * (p - mean).transpose();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
    point[e] = mean;
    direction[e] = eig.eigenvectors().col(1);
  }
  // Corner k is where edge k-1 (corner k-1 -> k) meets edge k (corner k -> k+1).
  std::array<Eigen::Vector2d, 4> refined;
  for (int k = 0; k < 4; ++k) {
    const int e0 = (k + 3) % 4, e1 = k;
    Eigen::Matrix2d A;
    A.col(0) = direction[e0];
    A.col(1) = -direction[e1];
    if (std::abs(A.determinant()) < 1e-3) return;
    const Eigen::Vector2d s = A.inverse() * (point[e1] - point[e0]);
    refined[k] = point[e0] + s(0) * direction[e0];
    // A corner that moves by more than the search range found something else: keep the library's.
    if ((refined[k] - d->corners[k]).norm() > 2 * range) return;
  }
  d->corners = refined;
}

}  // namespace

std::string CornerRefinementToString(CornerRefinement refinement) {
  return refinement == CornerRefinement::kNone ? "none" : "edgelines";
}

bool StringToCornerRefinement(const std::string& name, CornerRefinement* refinement) {
  if (name == "none") *refinement = CornerRefinement::kNone;
  else if (name == "edgelines") *refinement = CornerRefinement::kEdgeLines;
  else return false;
  return true;
}

void ValidateDetectorOptions(const DetectorOptions& o) {
  if (!(o.decimation >= 1) || !std::isfinite(o.decimation)) {
    ThrowInputError("detector.decimation", "must be >= 1, got " + FormatDouble(o.decimation));
  }
  if (!std::isfinite(o.blur)) ThrowInputError("detector.blur", "must be finite");
  if (!(o.decode_sharpening >= 0)) ThrowInputError("detector.decode_sharpening", "must be >= 0");
  if (o.threads < 1) ThrowInputError("detector.threads", "must be >= 1, got " + std::to_string(o.threads));
  if (o.max_hamming < 0 || o.max_hamming > 2) {
    ThrowInputError("detector.max_hamming", "must be 0, 1 or 2, got " + std::to_string(o.max_hamming),
                    "3 or more needs gigabytes of decoding tables");
  }
  if (!(o.edge_search_px > 0)) ThrowInputError("detector.edge_search_px", "must be positive");
}

std::string DetectorOptionsKey(TagFamily family, const DetectorOptions& o) {
  std::ostringstream s;
  s << "family=" << TagFamilyToString(family) << " decimation=" << FormatDouble(o.decimation)
    << " blur=" << FormatDouble(o.blur) << " refine_edges=" << (o.refine_edges ? 1 : 0)
    << " decode_sharpening=" << FormatDouble(o.decode_sharpening) << " max_hamming=" << o.max_hamming
    << " refinement=" << CornerRefinementToString(o.refinement)
    << " edge_search_px=" << FormatDouble(o.edge_search_px) << " convention=opencv-v1";
  return s.str();
}

struct TagDetector::Impl {
  explicit Impl(TagFamily family) : family(family) {}
  internal::AprilTagFamilyHandle family;
  apriltag_detector_t* detector = nullptr;
  int width_at_border = 0;
};

TagDetector::TagDetector(TagFamily family, const DetectorOptions& options)
    : family_(family), options_(options), impl_(std::make_unique<Impl>(family)) {
  ValidateDetectorOptions(options);
  impl_->detector = apriltag_detector_create();
  LEGTRACK_CHECK(impl_->detector != nullptr) << "apriltag_detector_create failed";
  apriltag_detector_add_family_bits(impl_->detector, impl_->family.get(), options.max_hamming);
  impl_->detector->quad_decimate = static_cast<float>(options.decimation);
  impl_->detector->quad_sigma = static_cast<float>(options.blur);
  impl_->detector->refine_edges = options.refine_edges;
  impl_->detector->decode_sharpening = options.decode_sharpening;
  impl_->detector->nthreads = options.threads;
  impl_->width_at_border = impl_->family.get()->width_at_border;
}

TagDetector::~TagDetector() {
  if (impl_ && impl_->detector != nullptr) apriltag_detector_destroy(impl_->detector);
}

std::vector<TagDetection> TagDetector::Detect(const GrayImage& image) const {
  LEGTRACK_CHECK(image.width > 0 && image.height > 0 &&
                 image.pixels.size() == static_cast<size_t>(image.width) * image.height)
      << "bad image " << image.width << "x" << image.height;
  // The library reads through `stride` and never writes the input.
  image_u8_t im{image.width, image.height, image.width, const_cast<uint8_t*>(image.pixels.data())};
  zarray_t* found = apriltag_detector_detect(impl_->detector, &im);
  std::vector<TagDetection> detections;
  detections.reserve(zarray_size(found));
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* det = nullptr;
    zarray_get(found, i, &det);
    TagDetection d;
    d.id = det->id;
    d.hamming = det->hamming;
    d.decision_margin = det->decision_margin;
    for (int k = 0; k < 4; ++k) {
      d.corners[k] = Eigen::Vector2d(det->p[k][0] + kLibraryToOpenCv, det->p[k][1] + kLibraryToOpenCv);
    }
    detections.push_back(d);
  }
  apriltag_detections_destroy(found);

  if (options_.refinement == CornerRefinement::kEdgeLines) {
    for (TagDetection& d : detections) RefineByEdgeLines(image, impl_->width_at_border, options_.edge_search_px, &d);
  }
  std::sort(detections.begin(), detections.end(), [](const TagDetection& a, const TagDetection& b) {
    if (a.id != b.id) return a.id < b.id;
    if (a.corners[0].x() != b.corners[0].x()) return a.corners[0].x() < b.corners[0].x();
    return a.corners[0].y() < b.corners[0].y();
  });
  return detections;
}

}  // namespace legtrack::calib
