#include "model/anthropometry.h"

#include <cmath>

namespace legtrack {
namespace {

namespace dc = drillis_contini;
// Hip joint centres as a fraction of the hip breadth (see the header).
constexpr double kHipCentreFraction = 0.52;

// Reference adult for the girths.
constexpr double kReferenceHeight = 1.75;
constexpr double kReferenceMass = 70.0;
constexpr double kPelvisGirth = 0.96;
constexpr double kThighGirth = 0.52;
constexpr double kShankGirth = 0.37;

}  // namespace

bool AnthropometricMeasures::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error) *error = message;
    return false;
  };
  if (!(height > 0.5 && height < 2.5)) return fail("height must be in (0.5, 2.5) m");
  if (!(mass > 10.0 && mass < 300.0)) return fail("mass must be in (10, 300) kg");
  const std::pair<const char*, double> optional[] = {
      {"thigh_length", thigh_length}, {"shank_length", shank_length}, {"ankle_height", ankle_height},
      {"foot_length", foot_length},   {"foot_breadth", foot_breadth}, {"hip_width", hip_width},
      {"pelvis_girth", pelvis_girth}, {"thigh_girth", thigh_girth},   {"shank_girth", shank_girth},
  };
  for (const auto& [name, value] : optional) {
    if (!(value >= 0.0 && value < 3.0)) {
      return fail(std::string(name) + " must be 0 (derived) or a positive length below 3 m");
    }
  }
  if (thigh_girth > 0 && pelvis_girth > 0 && thigh_girth >= pelvis_girth) {
    return fail("thigh_girth must be smaller than pelvis_girth");
  }
  return true;
}

AnthropometricMeasures AnthropometricMeasures::Resolved() const {
  AnthropometricMeasures r = *this;
  const double h = height;
  const double girth_scale = std::sqrt((mass / height) / (kReferenceMass / kReferenceHeight));
  auto fill = [](double& value, double derived) {
    if (value <= 0.0) value = derived;
  };
  fill(r.thigh_length, dc::kThighLength * h);
  fill(r.shank_length, dc::kShankLength * h);
  fill(r.ankle_height, dc::kAnkleHeight * h);
  fill(r.foot_length, dc::kFootLength * h);
  fill(r.foot_breadth, dc::kFootBreadth * h);
  fill(r.hip_width, kHipCentreFraction * dc::kHipBreadth * h);
  fill(r.pelvis_girth, kPelvisGirth * girth_scale);
  fill(r.thigh_girth, kThighGirth * girth_scale);
  fill(r.shank_girth, kShankGirth * girth_scale);
  return r;
}

}  // namespace legtrack
