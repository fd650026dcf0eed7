#include "model/shaped_model.h"

#include <cmath>
#include <limits>

#include "core/csv.h"
#include "core/error.h"
#include "model/kinematics.h"

namespace legtrack {
namespace {

// S of leg_model.h for one segment at `shape` (identity for an unscaled segment).
Eigen::Matrix3d ShapeMatrix(const LegModel& model, int segment, const Eigen::VectorXd& shape) {
  const LegModel::SegmentData& d = model.segment_data(segment);
  if (d.shape_index < 0) return Eigen::Matrix3d::Identity();
  const Eigen::VectorXd& ref = model.reference_shape();
  const double l = shape[d.shape_index] / ref[d.shape_index];
  const double g = shape[d.shape_index + 1] / ref[d.shape_index + 1];
  const Eigen::Vector3d a = d.length_axis;
  return g * Eigen::Matrix3d::Identity() + (l - g) * a * a.transpose();
}

Eigen::Vector3d RoundToFloat(const Eigen::Vector3d& v) { return v.cast<float>().cast<double>(); }

}  // namespace

LegModelDefinition DefinitionWithShape(const LegModel& model, const Eigen::VectorXd& shape,
                                       const std::string& where) {
  if (shape.size() != model.num_shape_parameters()) {
    ThrowInputError(where, "has " + std::to_string(shape.size()) + " values, the model '" + model.name() + "' has " +
                               std::to_string(model.num_shape_parameters()) + " shape parameters");
  }
  for (int i = 0; i < shape.size(); ++i) {
    if (!(std::isfinite(shape[i]) && shape[i] > 0.0)) {
      ThrowInputError(where + " " + model.shape_parameter_names()[i], "= " + FormatDouble(shape[i]) + ": must be > 0 (m)");
    }
  }
  LegModelDefinition def = model.definition();
  // Joint centres and markers: scaled in the segment frame they are given in.
  for (int k = 1; k < model.num_segments(); ++k) {
    def.segments[k].origin_in_parent = ShapeMatrix(model, model.segment_parent(k), shape) *
                                       model.definition().segments[k].origin_in_parent;
  }
  for (auto& marker : def.markers) {
    const int k = model.SegmentIndex(marker.segment);
    marker.offset = ShapeMatrix(model, k, shape) * marker.offset;
  }
  for (int k = 0; k < model.num_segments(); ++k) {
    const int s = model.segment_data(k).shape_index;
    if (s < 0) continue;
    def.segments[k].scaling->length = shape[s];
    def.segments[k].scaling->girth = shape[s + 1];
  }
  // Vertices: the model posed at the zero pose (identity root: the pelvis frame) and `shape`.
  LegState state(model);
  UpdateKinematics(model, PoseParameters::Zero(), shape, &state);
  PoseVertices(model, &state);
  double old_min_z = std::numeric_limits<double>::infinity();
  double new_min_z = std::numeric_limits<double>::infinity();
  for (int v = 0; v < model.num_vertices(); ++v) {
    old_min_z = std::min(old_min_z, model.definition().mesh.vertices[v].z());
    def.mesh.vertices[v] = RoundToFloat(state.vertices_in_world()[v]);
    new_min_z = std::min(new_min_z, def.mesh.vertices[v].z());
  }
  if (model.num_vertices() > 0) def.standing_height += old_min_z - new_min_z;
  def.anthropometry.reset();  // the measures no longer describe this shape
  return def;
}

}  // namespace legtrack
