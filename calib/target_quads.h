// A calibration target's printed faces as textured quads for render/textured_scene.h, so that views
// of a target (the simulator's calibration views, the detector tests and benchmark) are drawn by the
// one ray-casting renderer, through any camera of core/camera.h.
//
// Each face becomes one TexturedQuad whose texture is the print sampled at texel centres from the
// face's pattern (FacePattern::IsBlack). With texel edges on every edge of the print (the code cells
// of the tags, the squares of a chessboard, the cells of ChArUco markers), the texture is the sheet
// exactly: a binary print, no blur, and the renderer integrates it exactly by area.
#pragma once

#include <cstdint>
#include <vector>

#include "calib/target.h"
#include "core/rigid.h"
#include "render/textured_scene.h"

namespace legtrack {

struct TargetQuadOptions {
  uint8_t black = 25;   // gray value of printed black (the simulator's lab light)
  uint8_t white = 225;  // gray value of printed white
  // Texel edge, metres; 0 (default): the largest that puts every edge of each face's print on texel
  // edges (PrintTexelSize). >= 0.
  double texel_m = 0.0;
  // > 0: every face is drawn as a square of this edge (metres) from its origin, e.g. the cube's
  // edge_length: the sheet's size_m is rounded up to whole dots at its DPI, and the part beyond the
  // cube's edge is trimmed; texels are then face_edge_m / round(face_edge_m / texel) wide. 0
  // (default): each face its sheet's size, rounded up to whole texels (white beyond the print). >= 0.
  double face_edge_m = 0.0;

  // InputError naming the field for a negative or non-finite value, or black not darker than white.
  void Validate() const;
};

// One quad per face of `target` posed at world_from_target (face corners origin, origin + w x_axis,
// origin + w x_axis + h y_axis, origin + h y_axis: the texture's row 0 along the sheet's top). Either
// side of a quad is visible (the renderer's rule); a closed cube hides its back faces itself.
// InputError when a face's print has no texel grid through all its edges (PrintTexelSize) or the
// texture would exceed 4096 x 4096 texels.
std::vector<TexturedQuad> TargetQuads(const Target& target, const Rigid3d& world_from_target,
                                      const TargetQuadOptions& options = {});

// The largest texel edge (metres) that is a whole fraction (1/1 .. 1/64) of the smallest black cell of
// `face` and puts every edge of its black cells on texel edges, to 1e-9 m; InputError naming the face
// when there is none. A face without black cells: its shorter side.
double PrintTexelSize(const Target& target, const PrintedFace& face);

}  // namespace legtrack
