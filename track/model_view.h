// The posed subject model seen by one camera (section 2.3's "projected surface model"): its
// silhouette mask, region of interest and occluding contour points, each knowing the model mesh edge
// (two model vertices and the parameter between them) its 3-D surface point lies on, so that a
// correspondence can be re-linearised at any pose (track/pose_solver.h).
//
// Drawn by the project's rasteriser (render/rasterizer.h) from the vertices projected through the
// camera's distorted model (core/camera.h), with the sub-pixel occluding contour: its points are the
// exact silhouette-boundary crossings between pixel centres (render/rasterizer.h ContourPoint).
//
// The leg model ends at the waist, where the person goes on (the trunk): the pelvis's top rim is a
// cut through the body, not an occluding contour, so contour points on the pelvis above
// ModelViewOptions::waist_height are dropped (not matched).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/tri_mesh.h"
#include "model/leg_model.h"
#include "track/pixel_rect.h"

namespace legtrack {

class OptionVisitor;

struct ModelViewOptions {
  // Contour points on the pelvis segment higher than this above the pelvis origin (pelvis frame z, m)
  // are the waist cut and are dropped. The generated model's pelvis reaches about 0.1-0.15 m above
  // its origin; default 0.04 m drops its top rim.
  double waist_height = 0.04;
  // Keep every k-th contour point (>= 1): about one point per pixel of contour; 2 halves the solver's
  // rows at no measurable loss of accuracy.
  int contour_stride = 2;
  // Margin added around the silhouette's bounding box for the region of interest, px (>= 0).
  int roi_margin = 24;
  void Validate() const;
};
void VisitFields(ModelViewOptions& options, OptionVisitor& visit);

// A point of the model's occluding contour in one camera.
struct ModelContourPoint {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();   // image point, px
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();  // unit, out of the silhouette
  int vertex_a = 0, vertex_b = 0;                    // model vertices of the mesh edge
  double edge_parameter = 0.0;                       // X = (1 - t) X_a + t X_b
  int segment = 0;                                   // model segment
};

class ModelView {
 public:
  explicit ModelView(const ModelViewOptions& options = {});
  ~ModelView();
  ModelView(ModelView&&) noexcept;
  ModelView& operator=(ModelView&&) noexcept;

  // Projects `posed_mesh` (the model's mesh posed into the world, model/kinematics.h PoseMeshInto:
  // same vertex order as the model) into `camera` and draws it. `model` gives the segments' frames
  // for the waist test. No allocation after the first call for a model and image size.
  void Render(const LegModel& model, const TriMesh& posed_mesh, const Rigid3d& world_from_pelvis,
              const Camera& camera);

  // Of the last Render: 255 where the model covers the pixel centre, else 0 (camera size).
  const ImageU8& mask() const;
  // The silhouette's bounding box grown by roi_margin, clipped to the image; empty if nothing is seen.
  const PixelRect& roi() const;
  const std::vector<ModelContourPoint>& contour() const;
  int num_covered_pixels() const;
  // Contour points dropped as the waist cut.
  int num_waist_points() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace legtrack
