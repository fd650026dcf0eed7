#include "calib/target_quads.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "calib/sheet_raster.h"
#include "calib/target_generator.h"
#include "core/csv.h"
#include "core/error.h"

namespace legtrack {

namespace {

constexpr int kMaxTexelsAcross = 4096;
constexpr double kEdgeTolerance_m = 1e-9;

bool OnGrid(double coordinate_m, double texel_m) {
  return std::abs(coordinate_m - std::round(coordinate_m / texel_m) * texel_m) <= kEdgeTolerance_m;
}

int TexelsAcross(double extent_m, double texel_m, const std::string& face) {
  const double n = std::ceil(extent_m / texel_m - 1e-6);
  if (!(n >= 1) || n > kMaxTexelsAcross) {
    ThrowInputError("face " + face, "a texture of " + FormatDouble(n) + " texels across (" + FormatDouble(extent_m) +
                                        " m in texels of " + FormatDouble(texel_m) + " m); at most " +
                                        std::to_string(kMaxTexelsAcross));
  }
  return static_cast<int>(n);
}

TexturedQuad FaceQuad(const FacePattern& pattern, const PrintedFace& face, const Rigid3d& world_from_target,
                      double texel_m, const TargetQuadOptions& o) {
  int nx, ny;
  double wx, wy;  // drawn size, metres
  if (o.face_edge_m > 0.0) {
    nx = ny = std::max(1, static_cast<int>(std::lround(o.face_edge_m / texel_m)));
    if (nx > kMaxTexelsAcross) TexelsAcross(o.face_edge_m, texel_m, face.name);  // throws
    texel_m = o.face_edge_m / nx;
    wx = wy = o.face_edge_m;
  } else {
    nx = TexelsAcross(face.size_m.x(), texel_m, face.name);
    ny = TexelsAcross(face.size_m.y(), texel_m, face.name);
    wx = nx * texel_m;
    wy = ny * texel_m;
  }
  TexturedQuad quad;
  quad.texture.Resize(nx, ny, 1);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      quad.texture.At(i, j) = pattern.IsBlack((i + 0.5) * texel_m, (j + 0.5) * texel_m) ? o.black : o.white;
    }
  }
  const Eigen::Vector3d x = wx * face.x_axis, y = wy * face.y_axis;
  quad.corners_in_world = {world_from_target * face.origin, world_from_target * (face.origin + x),
                           world_from_target * (face.origin + x + y), world_from_target * (face.origin + y)};
  return quad;
}

}  // namespace

void TargetQuadOptions::Validate() const {
  if (!(texel_m >= 0.0) || !std::isfinite(texel_m)) {
    ThrowInputError("TargetQuadOptions.texel_m = " + FormatDouble(texel_m), "must be >= 0 (0: automatic)");
  }
  if (!(face_edge_m >= 0.0) || !std::isfinite(face_edge_m)) {
    ThrowInputError("TargetQuadOptions.face_edge_m = " + FormatDouble(face_edge_m), "must be >= 0 (0: the sheet's size)");
  }
  if (black >= white) {
    ThrowInputError("TargetQuadOptions.black = " + std::to_string(black), "must be darker than white (" + std::to_string(white) + ")");
  }
}

double PrintTexelSize(const Target& target, const PrintedFace& face) {
  const double dot = face.PixelSize();
  std::vector<double> edges;
  double smallest = std::min(face.size_m.x(), face.size_m.y());
  for (const SheetRect& r : FacePattern(target, face).BlackRects()) {  // dots -> metres
    for (double e : {r.x0, r.y0, r.x1, r.y1}) edges.push_back(e * dot);
    smallest = std::min({smallest, (r.x1 - r.x0) * dot, (r.y1 - r.y0) * dot});
  }
  if (edges.empty()) return smallest;
  for (int k = 1; k <= 64; ++k) {
    const double texel = smallest / k;
    if (std::all_of(edges.begin(), edges.end(), [&](double e) { return OnGrid(e, texel); })) return texel;
  }
  ThrowInputError("face " + face.name, "no texel grid runs through every edge of its print (the smallest cell is " +
                                           FormatDouble(smallest) + " m)",
                  "give TargetQuadOptions.texel_m");
}

std::vector<TexturedQuad> TargetQuads(const Target& target, const Rigid3d& world_from_target,
                                      const TargetQuadOptions& options) {
  options.Validate();
  std::vector<TexturedQuad> quads;
  for (const PrintedFace& face : target.faces) {
    const double texel = options.texel_m > 0.0 ? options.texel_m : PrintTexelSize(target, face);
    quads.push_back(FaceQuad(FacePattern(target, face), face, world_from_target, texel, options));
  }
  return quads;
}

}  // namespace legtrack
