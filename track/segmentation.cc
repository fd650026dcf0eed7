#include "track/segmentation.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/csv.h"
#include "core/error.h"
#include "core/option_fields.h"
#include "core/text.h"
#include "track/local_statistics.h"

namespace legtrack {
namespace {

constexpr const char* kWhere = "SegmentationOptions";
// The curvature is clamped to +-1/px (a circle of 1 px radius): where |grad Phi| is small between
// reinitialisations the quotient would otherwise be unbounded.
constexpr float kMaxCurvature = 1.0f;
// The zero level within this many px of the band's edge triggers a reinitialisation.
constexpr float kBandRim = 2.0f;

[[noreturn]] void Refuse(const char* field, double value, const std::string& rule, const std::string& hint = "") {
  ThrowInputError(std::string(kWhere) + "." + field + " = " + FormatDouble(value), rule, hint);
}

template <typename T>
void EnsureSize(std::vector<T>* buffer, std::size_t size) {
  if (buffer->size() < size) buffer->resize(size);
}

// Central differences of phi at (x, y) of the roi, neighbours clamped to the roi.
struct Stencil {
  float c, l, r, u, d, ul, ur, dl, dr;
};

inline Stencil Neighbourhood(const ImageF& phi, const PixelRect& roi, int x, int y) {
  const int xl = std::max(x - 1, roi.x0), xr = std::min(x + 1, roi.x1 - 1);
  const float* up = phi.Row(std::max(y - 1, roi.y0));
  const float* mid = phi.Row(y);
  const float* down = phi.Row(std::min(y + 1, roi.y1 - 1));
  return {mid[x], mid[xl], mid[xr], up[x], down[x], up[xl], up[xr], down[xl], down[xr]};
}

inline float GradientNorm(const Stencil& s) {
  const float px = 0.5f * (s.r - s.l), py = 0.5f * (s.d - s.u);
  return std::sqrt(px * px + py * py);
}

// div(grad phi / |grad phi|), clamped to +-kMaxCurvature; 0 where the gradient vanishes. Branch-free,
// so the step's loop vectorises.
inline float Curvature(const Stencil& s) {
  const float px = 0.5f * (s.r - s.l), py = 0.5f * (s.d - s.u);
  const float pxx = s.r - 2.0f * s.c + s.l, pyy = s.d - 2.0f * s.c + s.u;
  const float pxy = 0.25f * (s.dr - s.dl - s.ur + s.ul);
  const float g2 = px * px + py * py;
  const float safe = std::max(g2, 1e-8f);
  const float k = (pxx * py * py - 2.0f * px * py * pxy + pyy * px * px) / (safe * std::sqrt(safe));
  return g2 < 1e-8f ? 0.0f : std::min(std::max(k, -kMaxCurvature), kMaxCurvature);
}

struct StepConstants {
  float dt, eps, nu, two_lambda;
};

// Phi after one explicit step of eq. (6) at a pixel.
inline float UpdatedValue(const Stencil& s, float data_term, float target, const StepConstants& c) {
  const float h_prime = c.eps / (static_cast<float>(M_PI) * (c.eps * c.eps + s.c * s.c));
  return s.c + c.dt * (h_prime * (data_term + c.nu * Curvature(s)) + c.two_lambda * (target - s.c));
}

// UpdatedValue over the pixels [x0, x1) of a band run in row `mid` (rows `up`, `down` clamped to the
// roi already), into out[0, x1 - x0): neighbours clamped to the roi's columns at its edges, a plain
// stencil (vectorised) between them.
void UpdateRun(const float* up, const float* mid, const float* down, const float* target, const float* data_term,
               int x0, int x1, const PixelRect& roi, const StepConstants& c, float* out) {
  auto clamped = [&](int x) {
    const int xl = x > roi.x0 ? x - 1 : x, xr = x + 1 < roi.x1 ? x + 1 : x;
    const Stencil s{mid[x], mid[xl], mid[xr], up[x], down[x], up[xl], up[xr], down[xl], down[xr]};
    out[x - x0] = UpdatedValue(s, data_term[x - x0], target[x], c);
  };
  int x = x0;
  for (; x < x1 && x == roi.x0; ++x) clamped(x);
  const int end = std::min(x1, roi.x1 - 1);
  for (; x < end; ++x) {
    const Stencil s{mid[x], mid[x - 1], mid[x + 1], up[x], down[x], up[x - 1], up[x + 1], down[x - 1], down[x + 1]};
    out[x - x0] = UpdatedValue(s, data_term[x - x0], target[x], c);
  }
  for (; x < x1; ++x) clamped(x);
}

void CheckRoi(const PixelRect& roi, int width, int height, const char* where) {
  if (roi.empty() || roi.x0 < 0 || roi.y0 < 0 || roi.x1 > width || roi.y1 > height) {
    std::ostringstream text;
    text << "the roi [" << roi.x0 << ", " << roi.x1 << ") x [" << roi.y0 << ", " << roi.y1 << ") is "
         << (roi.empty() ? "empty" : "not inside the image") << " of " << width << "x" << height;
    ThrowInputError(where, text.str(), "Clip the roi to the image (PixelRect::Grown clips)");
  }
}

}  // namespace

PixelRect PixelRect::Grown(int margin, int width, int height) const {
  return {std::max(0, x0 - margin), std::max(0, y0 - margin), std::min(width, x1 + margin),
          std::min(height, y1 + margin)};
}

void SegmentationOptions::Validate() const {
  auto finite = [](double v) { return std::isfinite(v); };
  if (!(nu >= 0.0) || !finite(nu)) Refuse("nu", nu, "must be a finite number >= 0", "The paper uses 1.5");
  if (!(lambda >= 0.0) || !finite(lambda)) Refuse("lambda", lambda, "must be a finite number >= 0", "The paper uses 0.05");
  if (!(heaviside_epsilon > 0.0) || !finite(heaviside_epsilon)) {
    Refuse("heaviside_epsilon", heaviside_epsilon, "must be a finite number of pixels > 0", "DESIGN.md uses 1 px");
  }
  if (!(window_sigma > 0.0) || !finite(window_sigma)) {
    Refuse("window_sigma", window_sigma, "must be a finite number of pixels > 0", "About 10 px at 480 rows");
  }
  if (!(statistics_cell >= 1.0) || !finite(statistics_cell)) {
    Refuse("statistics_cell", statistics_cell, "must be a finite number of pixels >= 1");
  }
  if (iterations < 1) Refuse("iterations", iterations, "must be >= 1");
  if (!(time_step > 0.0 && time_step <= 1.0)) {
    Refuse("time_step", time_step, "must be in (0, 1]: it is the fraction of the explicit step's stability limit",
           "Beyond 1 the curvature term's explicit step grows instead of decaying; take more iterations instead");
  }
  if (!(log_ratio_clamp > 0.0) || !finite(log_ratio_clamp)) {
    Refuse("log_ratio_clamp", log_ratio_clamp, "must be a finite number > 0");
  }
  if (!(min_standard_deviation > 0.0) || !finite(min_standard_deviation)) {
    Refuse("min_standard_deviation", min_standard_deviation, "must be a finite number of gray levels > 0");
  }
  if (statistics_interval < 1) Refuse("statistics_interval", statistics_interval, "must be >= 1");
  if (!(band >= 3.0) || !finite(band)) Refuse("band", band, "must be a finite number of pixels >= 3");
  if (reinitialise_interval < 1) Refuse("reinitialise_interval", reinitialise_interval, "must be >= 1");
  if (!(distance_clamp >= band) || !finite(distance_clamp)) {
    Refuse("distance_clamp", distance_clamp, "must be a finite number of pixels >= band (" + FormatDouble(band) + ")");
  }
}

void VisitFields(SegmentationOptions& o, OptionVisitor& v) {
  v.Field({"nu", "Curvature (length) weight of eq. (6)"}, &o.nu);
  v.Field({"lambda", "Shape term weight of eq. (6); 0 = no shape knowledge"}, &o.lambda);
  v.Field({"heaviside_epsilon", "Smoothed Heaviside width, px", kNoFlag}, &o.heaviside_epsilon);
  v.Field({"window_sigma", "Local density window sigma, px at 480 rows"}, &o.window_sigma);
  v.Field({"statistics_cell", "Statistics grid cell, px at 480 rows", kNoFlag}, &o.statistics_cell);
  v.Field({"iterations", "Explicit steps per contour evolution"}, &o.iterations);
  v.Field({"time_step", "Step as a fraction of the stability limit, (0, 1]", kNoFlag}, &o.time_step);
  v.Field({"log_ratio_clamp", "Clamp of log p1/p2", kNoFlag}, &o.log_ratio_clamp);
  v.Field({"min_standard_deviation", "Floor of the local standard deviations, gray levels", kNoFlag},
          &o.min_standard_deviation);
  v.Field({"statistics_interval", "Steps between recomputations of p1, p2", kNoFlag}, &o.statistics_interval);
  v.Field({"band", "Narrow band half-width, px"}, &o.band);
  v.Field({"reinitialise_interval", "Steps between reinitialisations of Phi", kNoFlag}, &o.reinitialise_interval);
  v.Field({"distance_clamp", "Clamp of the signed distances, px", kNoFlag}, &o.distance_clamp);
  v.Field({"record_energy", "Record the energy after every step", kNoFlag}, &o.record_energy);
}

double StableTimeStep(const SegmentationOptions& o) {
  double limit = M_PI * o.heaviside_epsilon / o.log_ratio_clamp;
  if (o.nu > 0.0) limit = std::min(limit, M_PI * o.heaviside_epsilon / (4.0 * o.nu));
  if (o.lambda > 0.0) limit = std::min(limit, 1.0 / (2.0 * o.lambda));
  return limit;
}

double WindowSigmaPx(const SegmentationOptions& o, int image_height) { return o.window_sigma * image_height / 480.0; }

int StatisticsCellPx(const SegmentationOptions& o, int image_height) {
  const double cell = std::round(o.statistics_cell * image_height / 480.0);
  return static_cast<int>(std::clamp(cell, 1.0, std::max(1.0, std::floor(WindowSigmaPx(o, image_height)))));
}

std::string SegmentationSummary::BriefReport() const {
  std::ostringstream out;
  out << CountOf(iterations, "step") << " of " << FormatDouble(time_step) << ", energy " << FormatDouble(energy)
      << " (data " << FormatDouble(data_energy) << ", length " << FormatDouble(length_energy) << ", shape "
      << FormatDouble(shape_energy) << ") over " << CountOf(band_pixels, "band pixel") << ", "
      << CountOf(inside_pixels, "pixel") << " inside, last step mean |dPhi| " << FormatDouble(mean_abs_update)
      << " px (max " << FormatDouble(max_abs_update) << "), " << CountOf(statistics_updates, "density update")
      << ", " << CountOf(reinitialisations, "reinitialisation");
  if (!finite) out << ", NON-FINITE values met";
  return out.str();
}

// The narrow band: per roi row the runs of pixels with |Phi| < band, and per band pixel (in run
// order) its data term, its next value and its distance at the reinitialisation.
struct LevelSetSegmenter::Band {
  struct Run {
    int y, x0, x1;
  };
  std::vector<Run> runs;
  std::size_t size = 0;
  std::vector<float> data_term;  // clamp(log p1/p2)
  std::vector<float> next;       // the step's new values
  std::vector<float> distance;   // |Phi| at the reinitialisation
  std::vector<std::pair<int, float>> interface;  // roi index, sub-pixel distance
  // Scratch of the distance transform (DistanceToPixels).
  std::vector<float> columns;   // per pixel: squared distance to the nearest target of its column
  std::vector<int> sites;       // a row's parabolas of the lower envelope
  std::vector<double> bounds;   // and where each one starts
};

namespace {

constexpr float kNoTarget = std::numeric_limits<float>::infinity();

// out[i] := exact Euclidean distance (px) from pixel i of the w x h grid to the nearest pixel whose
// mask value is nonzero (target_nonzero) or zero (else), +infinity where there is none; what
// cv::distanceTransform(DIST_L2, DIST_MASK_PRECISE) gives, without its per-call allocations: the
// separable exact transform (Felzenszwalb & Huttenlocher 2012), a pass over the columns, then the
// lower envelope of parabolas in every row.
void DistanceToPixels(const std::uint8_t* mask, bool target_nonzero, int w, int h, float* out,
                      std::vector<float>* columns, std::vector<int>* sites, std::vector<double>* bounds) {
  if (columns->size() < static_cast<std::size_t>(w) * h) columns->resize(static_cast<std::size_t>(w) * h);
  if (sites->size() < static_cast<std::size_t>(w)) sites->resize(w);
  if (bounds->size() < static_cast<std::size_t>(w) + 1) bounds->resize(w + 1);
  float* g = columns->data();
  auto is_target = [&](std::size_t i) { return (mask[i] != 0) == target_nonzero; };
  for (int x = 0; x < w; ++x) {
    int last = -1;  // the last target above, or none
    for (int y = 0; y < h; ++y) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (is_target(i)) last = y;
      g[i] = last < 0 ? kNoTarget : static_cast<float>(y - last) * static_cast<float>(y - last);
    }
    last = -1;  // the next target below
    for (int y = h - 1; y >= 0; --y) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      if (is_target(i)) last = y;
      if (last >= 0) g[i] = std::min(g[i], static_cast<float>(last - y) * static_cast<float>(last - y));
    }
  }
  int* v = sites->data();
  double* z = bounds->data();
  for (int y = 0; y < h; ++y) {
    const float* row = g + static_cast<std::size_t>(y) * w;
    float* dst = out + static_cast<std::size_t>(y) * w;
    int k = -1;
    for (int q = 0; q < w; ++q) {
      if (row[q] == kNoTarget) continue;
      const double fq = row[q] + static_cast<double>(q) * q;
      double s = -std::numeric_limits<double>::infinity();
      while (k >= 0) {
        s = (fq - (row[v[k]] + static_cast<double>(v[k]) * v[k])) / (2.0 * (q - v[k]));
        if (s > z[k]) break;
        --k;
      }
      ++k;
      v[k] = q;
      z[k] = k == 0 ? -std::numeric_limits<double>::infinity() : s;
      z[k + 1] = std::numeric_limits<double>::infinity();
    }
    if (k < 0) {
      std::fill_n(dst, w, kNoTarget);
      continue;
    }
    for (int q = 0, j = 0; q < w; ++q) {
      while (z[j + 1] < q) ++j;
      const double d = q - v[j];
      dst[q] = static_cast<float>(std::sqrt(d * d + row[v[j]]));
    }
  }
}

}  // namespace

LevelSetSegmenter::LevelSetSegmenter(const SegmentationOptions& options)
    : options_(options), statistics_(std::make_unique<internal::LocalStatistics>()), band_(std::make_unique<Band>()) {
  options_.Validate();
}
LevelSetSegmenter::~LevelSetSegmenter() = default;
LevelSetSegmenter::LevelSetSegmenter(LevelSetSegmenter&&) noexcept = default;
LevelSetSegmenter& LevelSetSegmenter::operator=(LevelSetSegmenter&&) noexcept = default;

// distance_ := signed distance of mask_ (nonzero inside) over the roi, +-0.5 px corrected, clamped.
void LevelSetSegmenter::SignedDistance(const PixelRect& roi, float clamp) {
  const int w = roi.width(), h = roi.height();
  const std::size_t n = roi.area();
  EnsureSize(&distance_, n);
  EnsureSize(&distance_out_, n);
  // Inside: the distance to the nearest outside pixel; outside: to the nearest inside one.
  DistanceToPixels(mask_.data(), false, w, h, distance_.data(), &band_->columns, &band_->sites, &band_->bounds);
  DistanceToPixels(mask_.data(), true, w, h, distance_out_.data(), &band_->columns, &band_->sites, &band_->bounds);
  for (std::size_t i = 0; i < n; ++i) {
    const float d = mask_[i] ? distance_[i] - 0.5f : 0.5f - distance_out_[i];
    distance_[i] = std::clamp(d, -clamp, clamp);
  }
}

void LevelSetSegmenter::ShapeFromMask(const ImageU8& mask, const PixelRect& roi, ImageF* phi0) {
  LEGTRACK_CHECK(phi0 != nullptr);
  if (mask.channels != 1 || !mask.IsValid()) {
    ThrowInputError("LevelSetSegmenter::ShapeFromMask", "the mask has " + CountOf(mask.channels, "channel") + ", not 1");
  }
  CheckRoi(roi, mask.width, mask.height, "LevelSetSegmenter::ShapeFromMask");
  if (phi0->width != mask.width || phi0->height != mask.height || phi0->channels != 1 || !phi0->IsValid()) {
    phi0->Resize(mask.width, mask.height, 1);
  }
  const int w = roi.width();
  EnsureSize(&mask_, roi.area());
  for (int y = roi.y0; y < roi.y1; ++y) {
    const std::uint8_t* in = mask.Row(y) + roi.x0;
    std::uint8_t* out = mask_.data() + static_cast<std::size_t>(y - roi.y0) * w;
    for (int x = 0; x < w; ++x) out[x] = in[x] ? 255 : 0;
  }
  SignedDistance(roi, static_cast<float>(options_.distance_clamp));
  for (int y = roi.y0; y < roi.y1; ++y) {
    std::copy_n(distance_.data() + static_cast<std::size_t>(y - roi.y0) * w, w, phi0->Row(y) + roi.x0);
  }
}

// Every buffer at its largest size for this roi, so that no later call at this roi or a smaller
// one allocates (the band and its lists can hold the whole roi).
void LevelSetSegmenter::ReserveBuffers(const PixelRect& roi) {
  const std::size_t n = roi.area();
  Band& band = *band_;
  for (auto* buffer : {&mask_, &mask_complement_}) EnsureSize(buffer, n);
  for (auto* buffer : {&distance_, &distance_out_, &band.data_term, &band.next, &band.distance}) EnsureSize(buffer, n);
  band.runs.reserve(static_cast<std::size_t>(roi.height()) * (roi.width() / 2 + 1));
  band.interface.reserve(n);
  EnsureSize(&band.columns, n);
  EnsureSize(&band.sites, static_cast<std::size_t>(roi.width()));
  EnsureSize(&band.bounds, static_cast<std::size_t>(roi.width()) + 1);
}

void LevelSetSegmenter::Reinitialise(const PixelRect& roi, ImageF* phi) {
  const int w = roi.width();
  Band& band = *band_;
  EnsureSize(&mask_, roi.area());
  band.interface.clear();
  // Pixels beside the zero level (a 4-neighbour of the other sign) keep their sub-pixel distance.
  for (int y = roi.y0; y < roi.y1; ++y) {
    const float* row = phi->Row(y);
    const float* up = phi->Row(std::max(y - 1, roi.y0));
    const float* down = phi->Row(std::min(y + 1, roi.y1 - 1));
    std::uint8_t* m = mask_.data() + static_cast<std::size_t>(y - roi.y0) * w;
    for (int x = roi.x0; x < roi.x1; ++x) {
      const bool in = row[x] > 0.0f;
      m[x - roi.x0] = in ? 255 : 0;
      const bool other = (row[std::max(x - 1, roi.x0)] > 0.0f) != in || (row[std::min(x + 1, roi.x1 - 1)] > 0.0f) != in ||
                         (up[x] > 0.0f) != in || (down[x] > 0.0f) != in;
      if (!other) continue;
      const float g = GradientNorm(Neighbourhood(*phi, roi, x, y));
      if (!(g > 0.1f) || !std::isfinite(row[x])) continue;
      const float d = std::clamp(row[x] / g, -1.0f, 1.0f);
      // Keep the sign: a pixel at Phi = 0 counts as outside.
      band.interface.emplace_back((y - roi.y0) * w + (x - roi.x0), in ? std::max(d, 1e-3f) : std::min(d, 0.0f));
    }
  }
  SignedDistance(roi, static_cast<float>(options_.distance_clamp));
  for (const auto& [index, value] : band.interface) distance_[index] = value;
  // Phi := the distance, and the band's runs.
  const float half_width = static_cast<float>(options_.band);
  band.runs.clear();
  band.size = 0;
  for (int y = roi.y0; y < roi.y1; ++y) {
    const float* d = distance_.data() + static_cast<std::size_t>(y - roi.y0) * w;
    std::copy_n(d, w, phi->Row(y) + roi.x0);
    for (int x = 0; x < w;) {
      if (std::fabs(d[x]) >= half_width) {
        ++x;
        continue;
      }
      const int start = x;
      while (x < w && std::fabs(d[x]) < half_width) ++x;
      band.runs.push_back({y, roi.x0 + start, roi.x0 + x});
      band.size += x - start;
    }
  }
  EnsureSize(&band.data_term, band.size);  // at most the roi's area (reserved in Evolve)
  EnsureSize(&band.next, band.size);
  EnsureSize(&band.distance, band.size);
  std::size_t k = 0;
  for (const Band::Run& run : band.runs) {
    const float* d = distance_.data() + static_cast<std::size_t>(run.y - roi.y0) * w - roi.x0;
    for (int x = run.x0; x < run.x1; ++x) band.distance[k++] = std::fabs(d[x]);
  }
  ++summary_.reinitialisations;
}

namespace {
// clamp(log p1/p2) at one pixel from its region moments (intensities / 255), summed over the
// channels; a window without one of the regions gives the other's side of the clamp.
float ClampedLogRatio(const internal::RegionMoments& m, const std::uint8_t* pixel, int channels, float floor,
                      float clamp) {
  // A window without one of the regions: the other wins (a relative weight below 1e-4).
  const float total = m.weight_object + m.weight_background;
  if (!(m.weight_object > 1e-4f * total)) return -clamp;
  if (!(m.weight_background > 1e-4f * total)) return clamp;
  float ratio = 1.0f, quadratic = 0.0f;
  for (int c = 0; c < channels; ++c) {
    const float v1 = std::max(m.var_object[c], floor), v2 = std::max(m.var_background[c], floor);
    const float i = pixel[c] * (1.0f / 255.0f);
    const float e1 = i - m.mean_object[c], e2 = i - m.mean_background[c];
    ratio *= v2 / v1;
    quadratic += e2 * e2 / (2.0f * v2) - e1 * e1 / (2.0f * v1);
  }
  return std::clamp(0.5f * std::log(ratio) + quadratic, -clamp, clamp);
}
}  // namespace

void LevelSetSegmenter::UpdateDensities(const ImageU8& image, const ImageF& phi, const PixelRect& roi) {
  statistics_->SetRegion(phi, options_.heaviside_epsilon);
  last_roi_ = roi;
  const int channels = image.channels;
  const float floor = static_cast<float>(std::pow(options_.min_standard_deviation / 255.0, 2));
  const float clamp = static_cast<float>(options_.log_ratio_clamp);
  Band& band = *band_;
  internal::RegionMoments m;
  std::size_t k = 0;
  for (const Band::Run& run : band.runs) {
    const std::uint8_t* pixel = image.Row(run.y) + static_cast<std::size_t>(run.x0) * channels;
    for (int x = run.x0; x < run.x1; ++x, pixel += channels, ++k) {
      statistics_->At(x, run.y, &m);
      band.data_term[k] = ClampedLogRatio(m, pixel, channels, floor, clamp);
    }
  }
  ++summary_.statistics_updates;
}

float LevelSetSegmenter::DataTermAt(const ImageU8& image, int x, int y) const {
  if (!last_roi_.Contains(x, y)) return 0.0f;
  internal::RegionMoments m;
  statistics_->At(x, y, &m);
  return ClampedLogRatio(m, image.Pixel(x, y), image.channels,
                         static_cast<float>(std::pow(options_.min_standard_deviation / 255.0, 2)),
                         static_cast<float>(options_.log_ratio_clamp));
}

// One explicit step of eq. (6) over the band (Jacobi: every update from the old values).
void LevelSetSegmenter::Step(const ImageF& phi0, const PixelRect& roi, ImageF* phi) {
  Band& band = *band_;
  const StepConstants constants{static_cast<float>(summary_.time_step), static_cast<float>(options_.heaviside_epsilon),
                                static_cast<float>(options_.nu), static_cast<float>(2.0 * options_.lambda)};
  std::size_t k = 0;
  for (const Band::Run& run : band.runs) {
    UpdateRun(phi->Row(std::max(run.y - 1, roi.y0)), phi->Row(run.y), phi->Row(std::min(run.y + 1, roi.y1 - 1)),
              phi0.Row(run.y), band.data_term.data() + k, run.x0, run.x1, roi, constants, band.next.data() + k);
    k += run.x1 - run.x0;
  }
  // Write back, with the step's statistics and the band's rim watched.
  const float rim = static_cast<float>(options_.band) - kBandRim;
  double sum_abs = 0.0, max_abs = 0.0;
  bool drift = false;
  k = 0;
  for (const Band::Run& run : band.runs) {
    float* row = phi->Row(run.y);
    for (int x = run.x0; x < run.x1; ++x, ++k) {
      float next = band.next[k];
      if (!std::isfinite(next)) {
        summary_.finite = false;
        next = row[x];
      }
      const float change = std::fabs(next - row[x]);
      sum_abs += change;
      max_abs = std::max<double>(max_abs, change);
      drift |= band.distance[k] >= rim && ((next > 0.0f) != (row[x] > 0.0f));
      row[x] = next;
    }
  }
  summary_.mean_abs_update = band.size ? sum_abs / band.size : 0.0;
  summary_.max_abs_update = max_abs;
  if (drift) needs_reinitialisation_ = true;
}

void LevelSetSegmenter::ComputeEnergy(const ImageF& phi0, const PixelRect& roi, const ImageF& phi) {
  const Band& band = *band_;
  const float eps = static_cast<float>(options_.heaviside_epsilon), inverse_eps = 1.0f / eps;
  double data = 0.0, length = 0.0, shape = 0.0;
  std::size_t k = 0;
  for (const Band::Run& run : band.runs) {
    const float* target = phi0.Row(run.y);
    for (int x = run.x0; x < run.x1; ++x, ++k) {
      const Stencil s = Neighbourhood(phi, roi, x, run.y);
      data -= internal::HeavisideFast(s.c, inverse_eps) * band.data_term[k];
      length += internal::HeavisideDerivative(s.c, eps) * GradientNorm(s);
      const double e = s.c - target[x];
      shape += e * e;
    }
  }
  summary_.data_energy = data;
  summary_.length_energy = options_.nu * length;
  summary_.shape_energy = options_.lambda * shape;
  summary_.energy = summary_.data_energy + summary_.length_energy + summary_.shape_energy;
}

const SegmentationSummary& LevelSetSegmenter::Evolve(const ImageU8& image, const ImageF& phi0, const PixelRect& roi,
                                                     ImageF* phi) {
  const char* where = "LevelSetSegmenter::Evolve";
  LEGTRACK_CHECK(phi != nullptr);
  if ((image.channels != 1 && image.channels != 3) || !image.IsValid() || image.empty()) {
    ThrowInputError(where, "the image has " + CountOf(image.channels, "channel") + " and " +
                               std::to_string(image.width) + "x" + std::to_string(image.height) + " pixels",
                    "Pass a non-empty 8-bit gray or BGR image");
  }
  for (const auto& [name, field] : {std::pair<const char*, const ImageF*>{"phi", phi}, {"phi0", &phi0}}) {
    if (field->width != image.width || field->height != image.height || field->channels != 1 || !field->IsValid()) {
      ThrowInputError(where, std::string(name) + " is " + std::to_string(field->width) + "x" +
                                 std::to_string(field->height) + "x" + std::to_string(field->channels) +
                                 ", the image " + std::to_string(image.width) + "x" + std::to_string(image.height),
                      "Give level sets of the image's size, 1 channel");
    }
  }
  CheckRoi(roi, image.width, image.height, where);
  std::vector<double> history = std::move(summary_.energy_per_step);  // keeps its capacity
  history.clear();
  summary_ = SegmentationSummary();
  summary_.energy_per_step = std::move(history);
  summary_.time_step = options_.time_step * StableTimeStep(options_);
  ReserveBuffers(roi);
  statistics_->SetImage(image, roi, WindowSigmaPx(options_, image.height), StatisticsCellPx(options_, image.height));
  needs_reinitialisation_ = true;
  for (int step = 0; step < options_.iterations; ++step) {
    const bool reinitialise = needs_reinitialisation_ || step % options_.reinitialise_interval == 0;
    if (reinitialise) {
      Reinitialise(roi, phi);
      needs_reinitialisation_ = false;
    }
    if (reinitialise || step % options_.statistics_interval == 0) UpdateDensities(image, *phi, roi);
    Step(phi0, roi, phi);
    ++summary_.iterations;
    if (options_.record_energy) {
      ComputeEnergy(phi0, roi, *phi);
      summary_.energy_per_step.push_back(summary_.energy);
    }
  }
  ComputeEnergy(phi0, roi, *phi);
  summary_.band_pixels = static_cast<int>(band_->size);
  int inside = 0;
  for (int y = roi.y0; y < roi.y1; ++y) {
    const float* row = phi->Row(y);
    for (int x = roi.x0; x < roi.x1; ++x) inside += row[x] > 0.0f;
  }
  summary_.inside_pixels = inside;
  return summary_;
}

std::vector<const void*> LevelSetSegmenter::BufferAddresses() const {
  std::vector<const void*> out = statistics_->BufferAddresses();
  const Band& b = *band_;
  for (const void* p : {static_cast<const void*>(mask_.data()), static_cast<const void*>(mask_complement_.data()),
                        static_cast<const void*>(distance_.data()), static_cast<const void*>(distance_out_.data()),
                        static_cast<const void*>(b.runs.data()), static_cast<const void*>(b.data_term.data()),
                        static_cast<const void*>(b.next.data()), static_cast<const void*>(b.distance.data()),
                        static_cast<const void*>(b.interface.data())}) {
    out.push_back(p);
  }
  return out;
}

bool BilinearPhi(const ImageF& phi, const Eigen::Vector2d& p, double* value) {
  if (!(p.x() >= 0.0 && p.y() >= 0.0 && p.x() <= phi.width - 1 && p.y() <= phi.height - 1)) return false;
  const int x0 = std::min(static_cast<int>(p.x()), std::max(phi.width - 2, 0));
  const int y0 = std::min(static_cast<int>(p.y()), std::max(phi.height - 2, 0));
  const int x1 = std::min(x0 + 1, phi.width - 1), y1 = std::min(y0 + 1, phi.height - 1);
  const double a = p.x() - x0, b = p.y() - y0;
  *value = (1 - a) * (1 - b) * phi.At(x0, y0) + a * (1 - b) * phi.At(x1, y0) + (1 - a) * b * phi.At(x0, y1) +
           a * b * phi.At(x1, y1);
  return true;
}

bool FindZeroCrossing(const ImageF& phi, const Eigen::Vector2d& start, const Eigen::Vector2d& dir,
                      double max_distance, double* t) {
  constexpr double kSpacing = 0.5;
  double v0;
  if (!BilinearPhi(phi, start, &v0) || !std::isfinite(v0)) return false;
  if (v0 == 0.0) {
    *t = 0.0;
    return true;
  }
  // Walk both ways at once; the crossing nearest t = 0 is the first found (forward wins a tie).
  double last[2] = {v0, v0};
  bool alive[2] = {true, true};
  const int steps = static_cast<int>(std::floor(max_distance / kSpacing));
  for (int i = 1; i <= steps && (alive[0] || alive[1]); ++i) {
    for (int side = 0; side < 2; ++side) {
      if (!alive[side]) continue;
      const double s = (side == 0 ? 1.0 : -1.0) * i * kSpacing;
      double v;
      if (!BilinearPhi(phi, start + s * dir, &v) || !std::isfinite(v)) {
        alive[side] = false;
        continue;
      }
      if ((v > 0.0) != (last[side] > 0.0) || v == 0.0) {
        const double previous = s - (side == 0 ? kSpacing : -kSpacing);
        const double f = last[side] / (last[side] - v);
        *t = previous + f * (s - previous);
        return std::fabs(*t) <= max_distance;
      }
      last[side] = v;
    }
  }
  return false;
}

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

double SupportScale(const ImageU8& image) { return std::max(1.0, image.height / 480.0); }

bool EdgeSupported(const LevelSetSegmenter& segmenter, const ImageU8& image, const Eigen::Vector2d& pixel,
                   const Eigen::Vector2d& normal, double threshold, double offset) {
  auto at = [&](const Eigen::Vector2d& p) {
    const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
    if (x < 0 || y < 0 || x >= image.width || y >= image.height) return 0.0f;
    return segmenter.DataTermAt(image, x, y);
  };
  const double scale = SupportScale(image);
  const double a = offset * scale, b = (offset + 1.5) * scale;
  const float inside = 0.5f * (at(pixel - a * normal) + at(pixel - b * normal));
  const float outside = 0.5f * (at(pixel + a * normal) + at(pixel + b * normal));
  const float t = static_cast<float>(threshold);
  return inside > t && outside < -t;
}

}  // namespace legtrack
