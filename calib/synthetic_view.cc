#include "calib/synthetic_view.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "calib/target_generator.h"
#include "core/error.h"

namespace legtrack {

Eigen::Vector2d ProjectToView(const PinholeView& view, const Eigen::Vector3d& point_in_target) {
  const Eigen::Vector3d p = view.cam_from_target * point_in_target;
  return Eigen::Vector2d(view.fx * p.x() / p.z() + view.cx, view.fy * p.y() / p.z() + view.cy);
}

ImageU8 RenderTargetView(const Target& target, const PinholeView& view, const SyntheticViewOptions& options) {
  LEGTRACK_CHECK(options.supersampling >= 1) << "supersampling " << options.supersampling;
  LEGTRACK_CHECK(!target.faces.empty()) << "target without faces";
  Eigen::Matrix3d K;
  K << view.fx, 0, view.cx, 0, view.fy, view.cy, 0, 0, 1;
  const Eigen::Vector3d camera_in_target = view.cam_from_target.Inverse().translation;

  struct VisibleFace {
    FacePattern pattern;
    Eigen::Matrix3d sheet_from_pixel;  // homography, pixel (OpenCV) -> sheet metres
    double width_m, height_m;
    int x0, y0, x1, y1;  // pixel bounding box
  };
  std::vector<VisibleFace> faces;
  for (const PrintedFace& face : target.faces) {
    const Eigen::Vector3d into_face = face.x_axis.cross(face.y_axis);
    if ((camera_in_target - face.origin).dot(into_face) >= 0) continue;  // seen from behind
    const double w = face.size_m.x(), h = face.size_m.y();
    Eigen::Matrix3d pixel_from_sheet;
    pixel_from_sheet.col(0) = K * (view.cam_from_target.rotation * face.x_axis);
    pixel_from_sheet.col(1) = K * (view.cam_from_target.rotation * face.y_axis);
    pixel_from_sheet.col(2) = K * (view.cam_from_target * face.origin);
    double bx0 = 1e300, by0 = 1e300, bx1 = -1e300, by1 = -1e300;
    bool in_front = true;
    for (const auto& [u, v] : {std::pair{0.0, 0.0}, std::pair{w, 0.0}, std::pair{0.0, h}, std::pair{w, h}}) {
      const Eigen::Vector3d q = view.cam_from_target * (face.origin + u * face.x_axis + v * face.y_axis);
      in_front = in_front && q.z() > 1e-6;
      const Eigen::Vector2d p = ProjectToView(view, face.origin + u * face.x_axis + v * face.y_axis);
      bx0 = std::min(bx0, p.x()), by0 = std::min(by0, p.y()), bx1 = std::max(bx1, p.x()), by1 = std::max(by1, p.y());
    }
    if (!in_front) continue;
    VisibleFace vf{FacePattern(target, face), pixel_from_sheet.inverse(), w, h,
                   std::max(0, static_cast<int>(std::floor(bx0)) - 1),
                   std::max(0, static_cast<int>(std::floor(by0)) - 1),
                   std::min(view.width - 1, static_cast<int>(std::ceil(bx1)) + 1),
                   std::min(view.height - 1, static_cast<int>(std::ceil(by1)) + 1)};
    faces.push_back(std::move(vf));
  }

  ImageU8 image(view.width, view.height, 1, options.background);
  const int s = options.supersampling;
  const double inv = 1.0 / (s * s);
  for (const VisibleFace& f : faces) {
    for (int y = f.y0; y <= f.y1; ++y) {
      for (int x = f.x0; x <= f.x1; ++x) {
        // Pixel (x, y) covers [x - 0.5, x + 0.5] x [y - 0.5, y + 0.5].
        int hits = 0;
        double sum = 0;
        for (int j = 0; j < s; ++j) {
          for (int i = 0; i < s; ++i) {
            const Eigen::Vector3d q =
                f.sheet_from_pixel * Eigen::Vector3d(x - 0.5 + (i + 0.5) / s, y - 0.5 + (j + 0.5) / s, 1.0);
            const double u = q.x() / q.z(), v = q.y() / q.z();
            if (u < 0 || v < 0 || u >= f.width_m || v >= f.height_m) continue;
            ++hits;
            sum += f.pattern.IsBlack(u, v) ? options.black : options.white;
          }
        }
        if (hits == 0) continue;
        // Samples of this pixel outside the face keep the colour already there (background or a
        // neighbouring face drawn earlier), weighted by their share.
        const double value = sum * inv + image.At(x, y) * (1.0 - hits * inv);
        image.At(x, y) = static_cast<uint8_t>(std::lround(std::clamp(value, 0.0, 255.0)));
      }
    }
  }
  return image;
}

}  // namespace legtrack
