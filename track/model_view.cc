#include "track/model_view.h"

#include <algorithm>
#include <limits>
#include <sstream>

#include "core/error.h"
#include "core/option_fields.h"
#include "render/rasterizer.h"

namespace legtrack {

void ModelViewOptions::Validate() const {
  auto fail = [](const char* field, const auto& value, const char* rule) {
    std::ostringstream where;
    where << "ModelViewOptions." << field << " = " << value;
    ThrowInputError(where.str(), rule);
  };
  if (!std::isfinite(waist_height)) fail("waist_height", waist_height, "must be finite (m)");
  if (contour_stride < 1) fail("contour_stride", contour_stride, "must be >= 1");
  if (roi_margin < 0) fail("roi_margin", roi_margin, "must be >= 0 (px)");
}

void VisitFields(ModelViewOptions& o, OptionVisitor& v) {
  v.Field({"waist_height", "Pelvis contour points above this height in the pelvis frame are the waist cut, m",
           kNoFlag},
          &o.waist_height);
  v.Field({"contour_stride", "Use every k-th model contour point", kNoFlag}, &o.contour_stride);
  v.Field({"roi_margin", "Margin around the projected model for the region of interest, px", kNoFlag},
          &o.roi_margin);
}

struct ModelView::Impl {
  explicit Impl(const ModelViewOptions& o) : options(o), rasterizer(MakeRasterOptions()) {}

  static RasterOptions MakeRasterOptions() {
    RasterOptions r;
    r.triangle_ids = true;
    r.mask = true;
    r.subpixel_contour = true;
    r.near = 0.05;
    return r;
  }

  void Project(const TriMesh& mesh, const Camera& camera) {
    const size_t n = mesh.vertices.size();
    pixels.resize(n);
    depths.resize(n);
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d in_cam = camera.cam_from_world * mesh.vertices[i];
      depths[i] = in_cam.z();
      if (!camera.ProjectPointInCam(in_cam, &pixels[i])) {
        pixels[i].setConstant(std::numeric_limits<double>::quiet_NaN());
        depths[i] = -1.0;  // skipped by the rasteriser's near test
      }
    }
  }

  void CollectContour(const TriMesh& mesh, const Rigid3d& world_from_pelvis) {
    contour.clear();
    num_waist = 0;
    const Rigid3d pelvis_from_world = world_from_pelvis.Inverse();
    const int root = 0;
    int k = 0;
    for (const ContourPoint& p : rasterizer.subpixel_contour()) {
      if (p.segment == root) {
        const Eigen::Vector3d in_world = (1.0 - p.edge_parameter) * mesh.vertices[p.vertex_a] +
                                         p.edge_parameter * mesh.vertices[p.vertex_b];
        if ((pelvis_from_world * in_world).z() > options.waist_height) {
          ++num_waist;
          continue;
        }
      }
      if (k++ % options.contour_stride != 0) continue;
      ModelContourPoint& out = contour.emplace_back();
      out.pixel = p.pixel;
      out.normal = p.normal;
      out.vertex_a = p.vertex_a;
      out.vertex_b = p.vertex_b;
      out.edge_parameter = p.edge_parameter;
      out.segment = p.segment;
    }
  }

  void ComputeRoi(int width, int height) {
    const RasterStats& s = rasterizer.stats();
    if (s.num_covered_pixels == 0) {
      roi = PixelRect{};
      return;
    }
    // The dirty rectangle bounds the drawn triangles; tighten it to the covered pixels.
    const ImageU8& m = rasterizer.mask();
    int x0 = s.dirty_x1, x1 = s.dirty_x0, y0 = s.dirty_y1, y1 = s.dirty_y0;
    for (int y = s.dirty_y0; y < s.dirty_y1; ++y) {
      const uint8_t* row = m.Pixel(0, y);
      for (int x = s.dirty_x0; x < s.dirty_x1; ++x) {
        if (row[x] == 0) continue;
        x0 = std::min(x0, x);
        x1 = std::max(x1, x + 1);
        y0 = std::min(y0, y);
        y1 = std::max(y1, y + 1);
      }
    }
    const int margin = options.roi_margin;
    roi = PixelRect{std::max(0, x0 - margin), std::max(0, y0 - margin), std::min(width, x1 + margin),
                   std::min(height, y1 + margin)};
  }

  ModelViewOptions options;
  Rasterizer rasterizer;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<double> depths;
  std::vector<ModelContourPoint> contour;
  PixelRect roi;
  int num_waist = 0;
};

ModelView::ModelView(const ModelViewOptions& options) {
  options.Validate();
  impl_ = std::make_unique<Impl>(options);
}
ModelView::~ModelView() = default;
ModelView::ModelView(ModelView&&) noexcept = default;
ModelView& ModelView::operator=(ModelView&&) noexcept = default;

void ModelView::Render(const LegModel& model, const TriMesh& posed_mesh, const Rigid3d& world_from_pelvis,
                       const Camera& camera) {
  Impl& m = *impl_;
  if (posed_mesh.vertices.size() != static_cast<size_t>(model.num_vertices())) {
    ThrowInputError("ModelView::Render", "the posed mesh has " + std::to_string(posed_mesh.vertices.size()) +
                                             " vertices, the model " + std::to_string(model.num_vertices()),
                    "Pose the model's own mesh (PoseMeshInto)");
  }
  m.Project(posed_mesh, camera);
  RasterMesh raster;
  raster.pixels = m.pixels;
  raster.depths = m.depths;
  raster.triangles = posed_mesh.triangles;
  raster.positions = posed_mesh.vertices;
  m.rasterizer.Render(raster, camera.width, camera.height);
  m.CollectContour(posed_mesh, world_from_pelvis);
  m.ComputeRoi(camera.width, camera.height);
}

const ImageU8& ModelView::mask() const { return impl_->rasterizer.mask(); }
const PixelRect& ModelView::roi() const { return impl_->roi; }
const std::vector<ModelContourPoint>& ModelView::contour() const { return impl_->contour; }
int ModelView::num_covered_pixels() const { return impl_->rasterizer.stats().num_covered_pixels; }
int ModelView::num_waist_points() const { return impl_->num_waist; }

}  // namespace legtrack
