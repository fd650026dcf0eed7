#include "calib/detector.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "calib/apriltag_family_internal.h"
#include "core/csv.h"
#include "core/enum_names.h"
#include "core/error.h"

namespace legtrack {
namespace {

// Library pixel centres are at (0.5, 0.5); OpenCV's at (0, 0).
constexpr double kLibraryToOpenCv = -0.5;

// The standard normal's distribution function Phi(z) and density phi(z) for |z| < kRange, as piecewise
// polynomials: on each interval of width 1/kPerUnit of |z|, the degree-kDegree interpolants of the
// upper tail Phi(-|z|) and of phi at the Chebyshev nodes, fitted once from long-double erfc and exp.
// Absolute error below 1.6e-16 (Phi) and 1.3e-16 (phi), against 6e-17 and 8e-17 for glibc's erfc
// and exp in double (measured against long double: tests/calib/detector_test.cc); relative error in
// the far tail (|z| ~ 9, Phi ~ 1e-19) about 1e-10, immaterial next to the 1-valued terms it is summed
// with. Two degree-8 polynomials and no transcendental call: the edge fit spent most of its time in
// erfc and exp (refined corners moved by at most 3e-11 px; the refinement costs 1.5x less CPU).
class NormalTable {
 public:
  static constexpr double kRange = 9.0;
  static constexpr int kPerUnit = 8, kDegree = 8;
  static constexpr int kIntervals = static_cast<int>(kRange) * kPerUnit;

  static const NormalTable& Get() {
    static const NormalTable table;
    return table;
  }
  // Phi(z) (returned) and phi(z) (*pdf), |z| < kRange.
  double Cdf(double z, double* pdf) const {
    const double a = std::abs(z);
    const int j = std::min(kIntervals - 1, static_cast<int>(a * kPerUnit));
    const double t = a - (j + 0.5) / kPerUnit;
    const double* c = &coefficients_[static_cast<size_t>(j) * 2 * (kDegree + 1)];
    // Estrin's scheme: a shorter dependency chain than Horner's (the fit is latency-bound here).
    const double t2 = t * t, t4 = t2 * t2;
    auto poly = [&](int f) {
      const double* a = c + f;
      const double low = (a[0] + a[2] * t) + t2 * (a[4] + a[6] * t);
      const double high = (a[8] + a[10] * t) + t2 * (a[12] + a[14] * t);
      return low + t4 * (high + t4 * a[16]);
    };
    static_assert(kDegree == 8, "Estrin's scheme below is written out for degree 8");
    const double tail = poly(0);
    *pdf = poly(1);
    return z < 0 ? tail : 1 - tail;
  }

 private:
  NormalTable() : coefficients_(static_cast<size_t>(kIntervals) * 2 * (kDegree + 1)) {
    constexpr int n = kDegree + 1;
    const long double pi = std::acos(-1.0L), half_width = 0.5L / kPerUnit;
    auto tail = [](long double z) { return 0.5L * std::erfc(z / std::sqrt(2.0L)); };
    auto density = [pi](long double z) { return std::exp(-0.5L * z * z) / std::sqrt(2 * pi); };
    // Monomial coefficients of the Chebyshev polynomials T_0..T_kDegree.
    long double chebyshev[n][n] = {};
    chebyshev[0][0] = 1, chebyshev[1][1] = 1;
    for (int k = 2; k < n; ++k) {
      for (int m = 0; m < n; ++m) chebyshev[k][m] = (m > 0 ? 2 * chebyshev[k - 1][m - 1] : 0) - chebyshev[k - 2][m];
    }
    // The Chebyshev nodes x_i and T_k(x_i) (by the recurrence, not by cos).
    long double node[n], at_node[n][n];
    for (int i = 0; i < n; ++i) {
      node[i] = std::cos(pi * (i + 0.5L) / n);
      at_node[0][i] = 1, at_node[1][i] = node[i];
      for (int k = 2; k < n; ++k) at_node[k][i] = 2 * node[i] * at_node[k - 1][i] - at_node[k - 2][i];
    }
    for (int j = 0; j < kIntervals; ++j) {
      const long double centre = (j + 0.5L) / kPerUnit;
      for (int f = 0; f < 2; ++f) {
        long double values[n], series[n];
        for (int i = 0; i < n; ++i) {
          const long double z = centre + half_width * node[i];
          values[i] = f == 0 ? tail(z) : density(z);
        }
        for (int k = 0; k < n; ++k) {
          long double sum = 0;
          for (int i = 0; i < n; ++i) sum += values[i] * at_node[k][i];
          series[k] = (k == 0 ? 1 : 2) * sum / n;
        }
        // In t = z - centre: s = t / half_width.
        for (int m = 0; m < n; ++m) {
          long double b = 0;
          for (int k = m; k < n; ++k) b += series[k] * chebyshev[k][m];
          coefficients_[static_cast<size_t>(j) * 2 * n + 2 * m + f] = static_cast<double>(b / std::pow(half_width, m));
        }
      }
    }
  }
  std::vector<double> coefficients_;  // per interval, per power m: tail, density
};

// The edge profile of a pixel-area-sampled, Gaussian-blurred step: the fraction of bright, at signed
// distance x (pixels) of a pixel centre from a straight edge whose unit normal is (cos a, sin a).
// The pixel square projects on the normal as the sum of two uniform variables of widths w1 = |cos a|
// and w2 = |sin a|, so the profile is E[Phi((x + u + v) / sigma)] over u ~ U(+-w1/2), v ~ U(+-w2/2):
// with psi1 = z Phi + phi and psi2 = ((z^2 + 1) Phi + z phi) / 2 (psi2' = psi1, psi1' = Phi),
//   profile = sigma^2 / (w1 w2) sum_k s_k psi2(z_k),  d/dx = sigma / (w1 w2) sum_k s_k psi1(z_k),
//   d/dsigma = sigma / (w1 w2) sum_k s_k Phi(z_k),  z_k = (x +- w1/2 +- w2/2) / sigma, s_k = +-1;
// for w2 -> 0 a single box: sigma / w1 sum_k s_k psi1(z_k), d/dx = 1 / w1 sum_k s_k Phi(z_k),
// d/dsigma = 1 / w1 sum_k s_k phi(z_k).
struct EdgeProfile {
  static constexpr double kSaturated = NormalTable::kRange;
  double w1, w2;  // w1 >= w2 >= 0, w1 >= 1/sqrt(2)
  const NormalTable& normal = NormalTable::Get();
  // |x| from which Value is 0 or 1 and its derivatives 0 (to rounding) for this sigma.
  double SaturatedDistance(double sigma) const { return 0.5 * (w1 + w2) + kSaturated * sigma; }
  double Value(double x, double sigma, double* slope, double* d_sigma) const {
    const double a = 0.5 * w1, b = 0.5 * w2;
    const bool single = w2 < 0.05;
    const int n = single ? 2 : 4;
    const double c[4] = {a + b, a - b, -a + b, -a - b};
    const double sign[4] = {1, -1, -1, 1};
    const double c1[2] = {a, -a}, sign1[2] = {1, -1};
    double value = 0, dx = 0, ds = 0;
    const double inverse_sigma = 1.0 / sigma;
    for (int k = 0; k < n; ++k) {
      const double z = (x + (single ? c1[k] : c[k])) * inverse_sigma;
      // Beyond |z| = kSaturated the Gaussian's tails are below 1e-18: Phi is 0 or 1 and phi 0 to
      // rounding, so the transcendental functions (most of the fit's time) are skipped.
      if (z < -kSaturated) continue;  // every term is 0
      double cdf = 1, pdf = 0;
      if (z < kSaturated) cdf = normal.Cdf(z, &pdf);
      const double psi1 = z * cdf + pdf;
      const double s = single ? sign1[k] : sign[k];
      if (single) {
        value += s * psi1, dx += s * cdf, ds += s * pdf;
      } else {
        value += s * 0.5 * ((z * z + 1) * cdf + z * pdf), dx += s * psi1, ds += s * cdf;
      }
    }
    if (single) {
      *slope = dx / w1, *d_sigma = ds / w1;
      return sigma / w1 * value;
    }
    *slope = sigma / (w1 * w2) * dx, *d_sigma = sigma / (w1 * w2) * ds;
    return sigma * sigma / (w1 * w2) * value;
  }
};

// One quad edge fitted to the raw pixels around it: intensity = dark + contrast * profile(n . (p - origin)
// - offset), n = the normal rotated by `angle` (all five parameters free, Levenberg-Marquardt).
// False when the fit fails (too few pixels, no contrast, no convergence).
bool FitEdge(const ImageU8& image, const Eigen::Vector2d& a, const Eigen::Vector2d& b, double range,
             Eigen::Vector2d* point, Eigen::Vector2d* direction) {
  const Eigen::Vector2d along0 = (b - a).normalized();
  const Eigen::Vector2d normal0(-along0.y(), along0.x());
  const double length = (b - a).norm();
  const Eigen::Vector2d origin = 0.5 * (a + b);
  // The pixels whose centres lie over the middle 70% of the edge within `range` of it.
  const double reach = 0.5 * length + range + 1;
  const int x0 = std::max(0, static_cast<int>(std::floor(origin.x() - reach)));
  const int x1 = std::min(image.width - 1, static_cast<int>(std::ceil(origin.x() + reach)));
  const int y0 = std::max(0, static_cast<int>(std::floor(origin.y() - reach)));
  const int y1 = std::min(image.height - 1, static_cast<int>(std::ceil(origin.y() + reach)));
  std::vector<Eigen::Vector2d> offsets;
  std::vector<double> values;
  double dark = 0, bright = 0;
  int num_dark = 0, num_bright = 0;
  // The columns of row y inside the slab |(p - origin) . u| <= h, widened by a pixel (the exact test
  // below decides): scanning only those instead of the edge's bounding square.
  auto narrow = [&](double dy, const Eigen::Vector2d& u, double h, int* from, int* to) {
    if (std::abs(u.x()) < 1e-9) return;
    const double l = (-h - dy * u.y()) / u.x(), r = (h - dy * u.y()) / u.x();
    *from = std::max(*from, static_cast<int>(std::floor(origin.x() + std::min(l, r))) - 1);
    *to = std::min(*to, static_cast<int>(std::ceil(origin.x() + std::max(l, r))) + 1);
  };
  offsets.reserve(static_cast<size_t>(2 * (0.7 * length + 2) * (range + 2)));
  values.reserve(offsets.capacity());
  for (int y = y0; y <= y1; ++y) {
    int from = x0, to = x1;
    narrow(y - origin.y(), along0, 0.35 * length, &from, &to);
    narrow(y - origin.y(), normal0, range, &from, &to);
    for (int x = from; x <= to; ++x) {
      const Eigen::Vector2d q = Eigen::Vector2d(x, y) - origin;
      const double t = q.dot(along0), s = q.dot(normal0);
      if (std::abs(t) > 0.35 * length || std::abs(s) > range) continue;
      offsets.push_back(q);
      values.push_back(image.At(x, y));
      if (s < -0.6 * range) dark += values.back(), ++num_dark;
      if (s > 0.6 * range) bright += values.back(), ++num_bright;
    }
  }
  if (offsets.size() < 12 || num_dark < 4 || num_bright < 4) return false;
  dark /= num_dark, bright /= num_bright;
  if (std::abs(bright - dark) < 20) return false;
  // Parameters: angle (rad), offset (px), dark, contrast, sigma (px).
  Eigen::Matrix<double, 5, 1> p;
  p << 0, 0, dark, bright - dark, 0.5;
  EdgeProfile profile{std::max(std::abs(normal0.x()), std::abs(normal0.y())),
                      std::min(std::abs(normal0.x()), std::abs(normal0.y()))};
  constexpr double kMinSigma = 0.05, kMaxSigma = 3.0;
  auto cost_and_normal_equations = [&](const Eigen::Matrix<double, 5, 1>& q, Eigen::Matrix<double, 5, 5>* jtj,
                                       Eigen::Matrix<double, 5, 1>* jtr) {
    const double c = std::cos(q(0)), s = std::sin(q(0));
    const Eigen::Vector2d n(c * normal0.x() - s * normal0.y(), s * normal0.x() + c * normal0.y());
    const Eigen::Vector2d dn(-n.y(), n.x());
    // Pixels beyond this distance are flat to rounding (every profile term saturated).
    const double saturated_distance = profile.SaturatedDistance(q(4));
    double cost = 0;
    jtj->setZero(), jtr->setZero();
    for (size_t i = 0; i < offsets.size(); ++i) {
      const double x = n.dot(offsets[i]) - q(1);
      if (std::abs(x) >= saturated_distance) {
        // Flat dark or bright, gradient only in dark and contrast (the general path to rounding).
        const double f = x > 0 ? 1.0 : 0.0;
        const double r = q(2) + q(3) * f - values[i];
        cost += r * r;
        (*jtj)(2, 2) += 1, (*jtj)(2, 3) += f, (*jtj)(3, 3) += f;
        (*jtr)(2) += r, (*jtr)(3) += f * r;
        continue;
      }
      double slope, d_sigma;
      const double f = profile.Value(x, q(4), &slope, &d_sigma);
      const double r = q(2) + q(3) * f - values[i];
      cost += r * r;
      const double g[5] = {q(3) * slope * dn.dot(offsets[i]), -q(3) * slope, 1.0, f, q(3) * d_sigma};
      // Upper triangle only, written out (Eigen's rank update of a 5x5 costs more than the model).
      for (int row = 0; row < 5; ++row) {
        for (int col = row; col < 5; ++col) (*jtj)(row, col) += g[row] * g[col];
        (*jtr)(row) += g[row] * r;
      }
    }
    *jtj = jtj->selfadjointView<Eigen::Upper>();
    return cost;
  };
  Eigen::Matrix<double, 5, 5> jtj, candidate_jtj;
  Eigen::Matrix<double, 5, 1> jtr, candidate_jtr;
  double cost = cost_and_normal_equations(p, &jtj, &jtr);
  double lambda = 1e-3;
  bool converged = false;
  for (int iteration = 0; iteration < 50 && !converged; ++iteration) {
    Eigen::Matrix<double, 5, 5> damped = jtj;
    for (int k = 0; k < 5; ++k) damped(k, k) += lambda * (jtj(k, k) + 1e-9);
    const Eigen::Matrix<double, 5, 1> step = damped.ldlt().solve(-jtr);
    Eigen::Matrix<double, 5, 1> candidate = p + step;
    candidate(4) = std::clamp(candidate(4), kMinSigma, kMaxSigma);
    const double candidate_cost = cost_and_normal_equations(candidate, &candidate_jtj, &candidate_jtr);
    if (std::isfinite(candidate_cost) && candidate_cost < cost) {
      converged = std::abs(step(1)) < 1e-4 && std::abs(step(0)) < 1e-6;
      p = candidate, cost = candidate_cost, jtj = candidate_jtj, jtr = candidate_jtr;
      lambda = std::max(1e-7, 0.3 * lambda);
    } else {
      lambda *= 10;
      converged = lambda > 1e6;  // no further decrease: at the minimum to rounding
    }
  }
  if (!std::isfinite(cost) || std::abs(p(1)) > range || std::abs(p(0)) > 0.2) return false;
  const double c = std::cos(p(0)), s = std::sin(p(0));
  const Eigen::Vector2d n(c * normal0.x() - s * normal0.y(), s * normal0.x() + c * normal0.y());
  *point = origin + p(1) * n;
  *direction = Eigen::Vector2d(-n.y(), n.x());
  return true;
}

// See CornerRefinement::kEdgeLines. Leaves the detection unchanged when an edge cannot be fitted.
void RefineByEdgeLines(const ImageU8& image, int width_at_border, double search_px, TagDetection* d) {
  double shortest = 1e300;
  for (int k = 0; k < 4; ++k) shortest = std::min(shortest, (d->corners[(k + 1) % 4] - d->corners[k]).norm());
  // The band reaches at most to within 0.8 px (the pixel footprint and some blur) of the next code
  // cell: inside the border cell lie the data bits, outside it the quiet zone ends.
  const double cell = shortest / width_at_border;
  const double range = std::min(search_px, std::max(0.4 * cell, cell - 0.8));
  if (range < 0.8) return;  // tag too small to refine
  Eigen::Vector2d point[4], direction[4];
  for (int e = 0; e < 4; ++e) {
    if (!FitEdge(image, d->corners[e], d->corners[(e + 1) % 4], range, &point[e], &direction[e])) return;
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

namespace internal {
double NormalCdf(double z, double* pdf) { return NormalTable::Get().Cdf(z, pdf); }

double EdgeProfileValue(double x, double sigma, double w1, double w2, double* slope, double* d_sigma) {
  return EdgeProfile{w1, w2}.Value(x, sigma, slope, d_sigma);
}
}  // namespace internal

namespace {

constexpr EnumName<CornerRefinement> kCornerRefinementNames[] = {
    {CornerRefinement::kNone, "none"},
    {CornerRefinement::kEdgeLines, "edgelines"},
};

}  // namespace

std::string CornerRefinementToString(CornerRefinement refinement) {
  return EnumToName(kCornerRefinementNames, refinement);
}

CornerRefinement StringToCornerRefinement(const std::string& name, const std::string& where) {
  return EnumFromName(kCornerRefinementNames, name, where, "corner refinement");
}

void DetectorOptions::Validate() const {
  const DetectorOptions& o = *this;
  if (!(o.decimation >= 1) || !std::isfinite(o.decimation)) {
    ThrowInputError("detector.decimation", "must be >= 1, got " + FormatDouble(o.decimation));
  }
  // Negative sharpens (the AprilTag library's quad_sigma); beyond 20 px the kernel would be wider than
  // the tags it is meant to find, and slow.
  if (!(std::abs(o.blur) <= 20.0)) {
    ThrowInputError("detector.blur (--blur)", "must be within [-20, 20] pixels, got " + FormatDouble(o.blur),
                    "Noisy images want about 0.8; 0 is none, negative sharpens");
  }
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
    << " edge_search_px=" << FormatDouble(o.edge_search_px) << " edge_model=area-gauss convention=opencv-v1";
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
  options.Validate();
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

std::vector<TagDetection> TagDetector::Detect(const ImageU8& image) const {
  LEGTRACK_CHECK(image.width > 0 && image.height > 0 && image.channels == 1 && image.IsValid())
      << "bad image " << image.width << "x" << image.height << "x" << image.channels << " (expected gray)";
  // The library reads through `stride` and never writes the input.
  image_u8_t im{image.width, image.height, image.width, const_cast<uint8_t*>(image.data.data())};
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

}  // namespace legtrack
