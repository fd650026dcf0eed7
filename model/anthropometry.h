// Anthropometric measures of a subject, and the published ratios that fill in what was not measured.
//
// A measured subject gives height and mass, optionally explicit segment lengths and girths; every
// value left at 0 is derived:
// - Lengths as fractions of standing height H from Drillis & Contini (1966), as tabulated by
//   D. A. Winter, "Biomechanics and Motor Control of Human Movement", 4th ed. (2009), fig. 4.1 /
//   table 4.1: hip (greater trochanter) height 0.530 H, knee height 0.285 H, ankle height 0.039 H,
//   foot length 0.152 H, foot breadth 0.055 H, hip breadth 0.191 H. Hence thigh = 0.245 H and
//   shank = 0.246 H, Winter's segment lengths.
// - Hip joint centre separation: 0.52 x hip breadth (0.17 m at H = 1.72 m), within the adult range
//   of hip-joint-centre regressions (Bell et al. 1990; Harrington et al. 2007 give 0.15-0.19 m).
// - Girths (circumferences) of a reference adult (1.75 m, 70 kg): buttock/hip 0.96 m, mid-thigh
//   0.52 m, calf 0.37 m (typical adult values; our choice, not a table). The foot's cross-section
//   follows from foot breadth and ankle height.
//   They scale with sqrt(mass / height): at fixed body proportions a segment's cross-section area
//   goes with mass per unit height, so for a geometrically similar body (mass ~ H^3) girth ~ H.
// - The subtalar joint centre sits below and behind the ankle centre by the offset of OpenSim's
//   gait2354 model (Delp et al. 1990), scaled by foot length.
#pragma once

#include <string>

namespace legtrack {

// Segment landmarks as fractions of standing height H (Drillis & Contini 1966, as drawn in Winter,
// "Biomechanics and Motor Control of Human Movement", 2009, Fig. 4.1). The generator's default
// lengths and the motion generator's default pelvis height both come from here.
namespace drillis_contini {
inline constexpr double kHipHeight = 0.530;    // greater trochanter (hip joint centre) above the floor
inline constexpr double kKneeHeight = 0.285;   // knee joint centre above the floor
inline constexpr double kAnkleHeight = 0.039;  // ankle joint centre above the floor
inline constexpr double kFootLength = 0.152;
inline constexpr double kFootBreadth = 0.055;
inline constexpr double kHipBreadth = 0.191;
inline constexpr double kThighLength = kHipHeight - kKneeHeight;    // 0.245
inline constexpr double kShankLength = kKneeHeight - kAnkleHeight;  // 0.246
}  // namespace drillis_contini

// Input measures. Units: metres and kilograms. Fields left at 0 are derived (see above).
struct AnthropometricMeasures {
  // Standing height, m. Range (0.5, 2.5).
  double height = 1.75;
  // Body mass, kg. Range (10, 300). Scales the girths.
  double mass = 70.0;
  // Hip joint centre to knee joint centre, m (0: 0.245 x height).
  double thigh_length = 0.0;
  // Knee joint centre to ankle joint centre, m (0: 0.246 x height).
  double shank_length = 0.0;
  // Ankle joint centre above the sole, m (0: 0.039 x height).
  double ankle_height = 0.0;
  // Heel to toe tip, m (0: 0.152 x height).
  double foot_length = 0.0;
  // Foot breadth across the metatarsal heads, m (0: 0.055 x height).
  double foot_breadth = 0.0;
  // Distance between the hip joint centres, m (0: 0.52 x 0.191 x height).
  double hip_width = 0.0;
  // Hip (buttock) circumference, m (0: 0.96 m scaled, see above).
  double pelvis_girth = 0.0;
  // Mid-thigh circumference, m (0: 0.52 m scaled).
  double thigh_girth = 0.0;
  // Maximum calf circumference, m (0: 0.37 m scaled).
  double shank_girth = 0.0;

  // Throws InputError "<where>: AnthropometricMeasures.<field> = <value>: <rule>" (no "<where>: "
  // when empty; e.g. a file:line:column) for the first value out of range, including a measured
  // length implausible for the height: each within [0.5, 2] x its Drillis & Contini proportion of the
  // height, the hip height (thigh + shank + ankle height) within [0.7, 1.3] x 0.530 x height, foot
  // breadth below foot length (see anthropometry.cc). A length that reads as cm or inches says so.
  void Validate(const std::string& where = "") const;
  // Every derived field filled in (all positive). Requires valid measures (Validate()).
  AnthropometricMeasures Resolved() const;

  friend bool operator==(const AnthropometricMeasures&, const AnthropometricMeasures&) = default;
};

class OptionVisitor;
// The fields of AnthropometricMeasures as declared options (core/option_fields.h).
void VisitFields(AnthropometricMeasures& options, OptionVisitor& visit);

}  // namespace legtrack
