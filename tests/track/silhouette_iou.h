// Test helper: how well a fitted model covers the true one, per camera: the fitted model drawn at its
// pose against the true model drawn at the true pose (track/model_view.h ModelView's masks, the
// whole image), pixels inside both over pixels inside either. Used by the shape fit's tests and the
// fit routes' overlap test (tests/track/shape_fit_test.cc, tests/track/fit_routes_iou_test.cc).
#pragma once

#include <vector>

#include "core/rig.h"
#include "core/tri_mesh.h"
#include "model/kinematics.h"
#include "model/leg_model.h"
#include "track/model_view.h"

namespace legtrack::test {

// `model` at `pose`: its kinematics and its posed mesh, ready for ModelView::Render.
struct PosedModel {
  PosedModel(const LegModel& model, const LegPose& pose) : state(model) {
    UpdateKinematics(model, pose, &state);
    PoseMeshInto(model, state, &mesh);
  }
  LegState state;
  TriMesh mesh;
};

// Per camera of `rig` (rig order): the IoU of `model` at `pose` against `truth` at `truth_pose`
// (0 for a camera that sees neither).
inline std::vector<double> SilhouetteIoU(const Rig& rig, const LegModel& model, const LegPose& pose,
                                         const LegModel& truth, const LegPose& truth_pose) {
  std::vector<double> iou;
  const PosedModel a(model, pose), b(truth, truth_pose);
  for (const Camera& camera : rig.cameras) {
    ModelView va, vb;
    va.Render(model, a.mesh, a.state.world_from_segment(0), camera);
    vb.Render(truth, b.mesh, b.state.world_from_segment(0), camera);
    int both = 0, either = 0;
    for (size_t i = 0; i < va.mask().data.size(); ++i) {
      const bool x = va.mask().data[i] != 0, y = vb.mask().data[i] != 0;
      both += x && y;
      either += x || y;
    }
    iou.push_back(either > 0 ? double(both) / either : 0.0);
  }
  return iou;
}

}  // namespace legtrack::test
