// A model definition with new shape parameters built in: what a subject fit writes as the subject's
// own model file.
#pragma once

#include <Eigen/Core>
#include <string>

#include "model/leg_model.h"

namespace legtrack {

// The definition of `model` re-based at `shape` (model.num_shape_parameters() values, metres, in
// shape_parameter_names() order, each > 0): every scaled segment's surface vertices, markers and its
// children's joint centres scaled in the segment frame as leg_model.h's S says, the scaling
// references set to `shape`, and standing_height moved by as much as the lowest vertex moved at the
// zero pose. Joint axes, limits and rotations are kept. Vertex coordinates are rounded to single
// precision (so the PLY file rereads exactly). The result posed at its reference shape puts every
// vertex, marker and joint centre where `model` posed at `shape` puts it (to float rounding).
// InputError naming `where` for a shape of the wrong size or a value that is not finite and > 0.
LegModelDefinition DefinitionWithShape(const LegModel& model, const Eigen::VectorXd& shape,
                                       const std::string& where = "shape");

}  // namespace legtrack
