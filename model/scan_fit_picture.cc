// The scan fit's picture: the fitted mesh over the scan, points coloured by residual.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/csv.h"
#include "core/error.h"
#include "core/image_file.h"
#include "core/option_fields.h"
#include "core/text.h"
#include "model/kinematics.h"
#include "model/scan_fit_outputs.h"
#include "render/legend_strip.h"
#include "render/picture.h"

namespace legtrack {
namespace {

constexpr Bgr8 kGood = Bgr8::FromRgb(44, 160, 44);
constexpr Bgr8 kFair = Bgr8::FromRgb(230, 200, 20);
constexpr Bgr8 kPoor = Bgr8::FromRgb(255, 127, 14);
constexpr Bgr8 kBad = Bgr8::FromRgb(214, 39, 40);
constexpr Bgr8 kOutlier = Bgr8::FromRgb(227, 119, 194);
constexpr Bgr8 kFloor = Bgr8::FromRgb(31, 119, 180);
constexpr Bgr8 kMesh = Bgr8::FromRgb(200, 200, 200);

Bgr8 ColourOf(double residual, const ScanFitPictureOptions& o) {
  if (std::isnan(residual)) return kFloor;
  if (!std::isfinite(residual)) return kOutlier;
  return residual < o.good ? kGood : residual < o.fair ? kFair : residual < o.poor ? kPoor : kBad;
}

// Paints the points over `image` (the view's pixels) far to near, 2 x 2 pixels each.
void DrawPoints(const ScanFitResult& fit, const std::vector<int>& ids, const LookAtView& view,
                const ScanFitPictureOptions& options, ImageU8* image) {
  const Rigid3d cam_from_world = view.CamFromWorld();
  const double f = view.FocalLength();
  const double cx = 0.5 * (view.width - 1), cy = 0.5 * (view.height - 1);
  std::vector<std::pair<double, int>> order;
  order.reserve(ids.size());
  for (int i : ids) {
    const Eigen::Vector3d x = cam_from_world * fit.points[i];
    if (x.z() > 0.01) order.emplace_back(-x.z(), i);
  }
  std::sort(order.begin(), order.end());
  for (const auto& [neg_z, i] : order) {
    const Eigen::Vector3d x = cam_from_world * fit.points[i];
    const int u = static_cast<int>(std::lround(f * x.x() / x.z() + cx));
    const int v = static_cast<int>(std::lround(f * x.y() / x.z() + cy));
    const Bgr8 c = ColourOf(fit.residuals[i], options);
    for (int dv = 0; dv < 2; ++dv) {
      for (int du = 0; du < 2; ++du) {
        const int uu = u + du, vv = v + dv;
        if (uu < 0 || vv < 0 || uu >= image->width || vv >= image->height) continue;
        image->SetBgr(uu, vv, c);
      }
    }
  }
}

// `bottom` under `top`, both 3 channels, the narrower widened with `fill`.
ImageU8 Stack(const ImageU8& top, const ImageU8& bottom, Bgr8 fill) {
  if (bottom.width == 0) return top;
  ImageU8 out(std::max(top.width, bottom.width), top.height + bottom.height, 3);
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      const ImageU8& src = y < top.height ? top : bottom;
      const int sy = y < top.height ? y : y - top.height;
      out.SetBgr(x, y, x < src.width ? src.Bgr(x, sy) : fill);
    }
  }
  return out;
}

ImageU8 Legend(const ScanFitPictureOptions& o, int width) {
  auto mm = [](double m) { return FormatFixed(1000.0 * m, m < 0.001 ? 1 : 0) + " mm"; };
  std::vector<LegendItem> items = {
      {"< " + mm(o.good), kGood},           {mm(o.good) + " - " + mm(o.fair), kFair},
      {mm(o.fair) + " - " + mm(o.poor), kPoor}, {"> " + mm(o.poor), kBad},
      {"outlier", kOutlier},                {"floor", kFloor},
  };
  LegendItem note;
  note.label = "left: from the front, right: from the subject's right; grey: fitted mesh";
  note.swatch = false;
  items.push_back(note);
  LegendStripOptions legend;
  legend.font_scale = std::clamp(0.5 * o.panel_width / 400.0, 0.35, 2.0);
  return DrawLegendStrip(items, width, legend);
}

}  // namespace

void ScanFitPictureOptions::Validate() const {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    ThrowInputError("ScanFitPictureOptions." + field + " = " + value, rule);
  };
  if (panel_width < 64 || panel_width > 4096) fail("panel_width", std::to_string(panel_width), "must be in [64, 4096]");
  if (panel_height < 64 || panel_height > 4096) fail("panel_height", std::to_string(panel_height), "must be in [64, 4096]");
  if (supersample < 1 || supersample > 8) fail("supersample", std::to_string(supersample), "must be in [1, 8]");
  if (max_points < 1) fail("max_points", std::to_string(max_points), "must be >= 1");
  if (!(good > 0.0 && good < fair && fair < poor && std::isfinite(poor))) {
    fail("good", FormatDouble(good), "must be > 0 and good < fair < poor (m), got fair " + FormatDouble(fair) +
                                         ", poor " + FormatDouble(poor));
  }
}

void VisitFields(ScanFitPictureOptions& o, OptionVisitor& v) {
  v.Field({"panel_width", "Width of each picture panel, pixels", kNoFlag}, &o.panel_width);
  v.Field({"panel_height", "Height of each picture panel, pixels", kNoFlag}, &o.panel_height);
  v.Field({"supersample", "Anti-aliasing of the mesh", kNoFlag}, &o.supersample);
  v.Field({"max_points", "Scan points drawn at most", kNoFlag}, &o.max_points);
  v.Field({"good", "Residual colour: green below, m", kNoFlag}, &o.good);
  v.Field({"fair", "Residual colour: yellow below, m", kNoFlag}, &o.fair);
  v.Field({"poor", "Residual colour: orange below, red above, m", kNoFlag}, &o.poor);
  v.Field({"legend", "Legend strip under the panels", kNoFlag}, &o.legend);
}

void WriteScanFitPicture(const ScanFitResult& fit, const std::filesystem::path& png_path,
                         const ScanFitPictureOptions& options) {
  options.Validate();
  const LegModel subject = LegModel::FromDefinition(fit.subject, "the fitted subject");
  LegState state(subject);
  UpdateKinematics(subject, fit.pose, &state);
  TriMesh mesh;
  PoseMeshInto(subject, state, &mesh);
  std::vector<int> ids(fit.points.size());
  std::iota(ids.begin(), ids.end(), 0);
  if (static_cast<int>(ids.size()) > options.max_points) {
    std::vector<int> strided;
    const double step = static_cast<double>(ids.size()) / options.max_points;
    for (int i = 0; i < options.max_points; ++i) strided.push_back(ids[static_cast<size_t>(i * step)]);
    ids.swap(strided);
  }
  PictureOptions picture;
  picture.supersample = options.supersample;
  picture.shading.segment_colours = {kMesh};
  picture.shading.background = Bgr8::FromRgb(255, 255, 255);
  const Eigen::Matrix3d R = fit.pose.world_from_pelvis.rotation;
  std::vector<ImageU8> panels;
  // Front (looking along the pelvis's -x) and the right side (looking along its +y), kept level.
  for (Eigen::Vector3d direction : {Eigen::Vector3d(-R(0, 0), -R(1, 0), 0.0), Eigen::Vector3d(R(0, 1), R(1, 1), 0.0)}) {
    if (direction.norm() < 1e-6) direction = Eigen::Vector3d::UnitX();
    const LookAtView view = FramingView({mesh}, direction.normalized(), options.panel_width, options.panel_height, 0.92);
    ImageU8 panel = RenderPicture({mesh}, view, picture);
    DrawPoints(fit, ids, view, options, &panel);
    panels.push_back(std::move(panel));
  }
  const Bgr8 white = Bgr8::FromRgb(255, 255, 255);
  ImageU8 image = TileImages(panels, 2, 4, white);
  if (options.legend) image = Stack(image, Legend(options, image.width), white);
  WritePng(png_path, image);
}

}  // namespace legtrack
