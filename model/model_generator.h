// A parametric lower-torso-and-legs model: segments, joints, shape parameters, markers and a closed
// surface per segment (pelvis, thighs, shanks, feet), built from a few anthropometric measures
// (model/anthropometry.h gives the ratios and their sources).
//
// Segments (pelvis frame conventions in model/leg_model.h; all segment frames parallel to the pelvis
// frame at the zero pose):
//   pelvis                 root; origin midway between the hip joint centres
//   thigh_r / thigh_l      origin at the hip joint centre; hip flexion, adduction, rotation
//   shank_r / shank_l      origin at the knee joint centre; knee (hinge about y)
//   talus_r / talus_l      origin at the ankle joint centre; ankle (oblique axis); no surface
//   foot_r / foot_l        origin at the subtalar joint centre; subtalar (oblique axis)
// The ankle and subtalar axes are those of OpenSim's gait2354 model (Delp et al. 1990, "An
// interactive graphics-based model of the lower extremity", IEEE TBME 37(8), axes after Inman 1976,
// "The Joints of the Ankle"): ankle_r (-0.10501355, -0.17402245, 0.97912632) in the tibia frame,
// subtalar_r (0.78717961, 0.60474746, -0.12094949) in the talus frame, both OpenSim (x forward, y up,
// z right), i.e. (x, -z, y) in ours. Left axes are mirrored (-M a) so the signs stay anatomical.
//
// Shape parameters (leg_model.h): pelvis length = hip joint centre distance (along y), its girth
// scales depth and height (x, z); thigh and shank length along -z with girth = mid-thigh and calf
// circumference; foot length along x with girth = circumference at the ball of the foot. The talus
// is not scaled (the subtalar offset stays as generated when the foot is rescaled).
//
// Surfaces: closed tubes with elliptical cross-sections whose circumference follows a profile along
// the segment (thigh tapering to the knee, calf bulge, foot flat on the floor), rounded at both ends
// and closed by an apex vertex: each segment's surface is a closed, outward-oriented 2-manifold of
// sphere topology. Neighbouring segments overlap at the joints. Vertex coordinates are rounded to
// single precision so that the PLY file (float coordinates) rereads exactly.
//
// Markers (Plug-in Gait names, on the surface at the zero pose): RASI LASI RPSI LPSI on the pelvis,
// RTHI RKNE on the thighs, RTIB RANK on the shanks, RHEE RTOE on the feet (and the L* mirrors).
#pragma once

#include <string>

#include "model/anthropometry.h"
#include "model/leg_model.h"

namespace legtrack {

struct MeshGeneratorOptions {
  // Vertices around each cross-section. Range [6, 256]. Triangles per segment = 2 x this x rings.
  int points_around = 32;
  // Cross-sections (rings) per segment. Range [3, 200] each. The defaults give 4,992 triangles and
  // 2,510 vertices in all; halve them for quick tests, double them for close-up pictures.
  int pelvis_rings = 10;
  int thigh_rings = 12;
  int shank_rings = 12;
  int foot_rings = 10;

  // Throws InputError "<where>: MeshGeneratorOptions.<field> = <value>: <rule>" (no "<where>: " when
  // empty) for the first value out of range.
  void Validate(const std::string& where = "") const;
};

class OptionVisitor;
// The fields of MeshGeneratorOptions as declared options (core/option_fields.h).
void VisitFields(MeshGeneratorOptions& options, OptionVisitor& visit);

// The model definition for `measures` (resolved; see AnthropometricMeasures::Resolved), with joint
// limits from LiteratureJointLimits(). InputError naming the field for invalid measures or options.
LegModelDefinition GenerateLegModelDefinition(const AnthropometricMeasures& measures,
                                              const MeshGeneratorOptions& options = {});
// The same, validated into a LegModel.
LegModel GenerateLegModel(const AnthropometricMeasures& measures, const MeshGeneratorOptions& options = {});

}  // namespace legtrack
