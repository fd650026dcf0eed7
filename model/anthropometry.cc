#include "model/anthropometry.h"

#include <cmath>
#include <cstdio>

#include "core/error.h"
#include "core/option_fields.h"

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

// Plausibility of measured lengths against the height H. Each bound is a generous multiple of the
// Drillis & Contini proportion (Winter 2009, table 4.1; see the header): a measured segment must lie
// within [0.5, 2] x its proportion of H (e.g. thigh 0.1225-0.49 H, ankle height 0.0195-0.078 H, hip
// width 0.0497-0.199 H). The factors are our choice, far wider than adults depart from these means,
// so that only a slip (a value in cm or inches, a wrong field) falls outside. The hip height they add up to
// (thigh + shank + ankle height, resolved) must lie within [0.7, 1.3] x 0.530 H, and the foot must be
// longer than broad.
constexpr double kLowFactor = 0.5;
constexpr double kHighFactor = 2.0;
constexpr double kHipHeightLowFactor = 0.7;
constexpr double kHipHeightHighFactor = 1.3;

std::string Metres(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.4g m", value);
  return text;
}

// "It looks like centimetres/inches: give metres (...)" when `value` in cm or inches falls within
// [low, high] m, else "".
std::string UnitSlip(double value, double low, double high) {
  if (value / 100.0 >= low && value / 100.0 <= high) {
    return "It looks like centimetres: give metres (" + Metres(value / 100.0) + ")";
  }
  if (value * 0.0254 >= low && value * 0.0254 <= high) {
    return "It looks like inches: give metres (" + Metres(value * 0.0254) + ")";
  }
  return "";
}

// The likely slip behind a length above its bound, as a hint.
std::string SlipHint(double value, double low, double high) {
  const std::string slip = UnitSlip(value, low, high);
  return slip.empty() ? "A value in cm or inches, or the wrong measure? Give metres, or leave it out (0) to derive it"
                      : slip;
}

// InputError "<where>: AnthropometricMeasures.<field> = <value>: <rule>. <hint>".
[[noreturn]] void Fail(const std::string& where, const std::string& field_and_value, const std::string& rule,
                       const std::string& hint = "") {
  ThrowInputError((where.empty() ? "" : where + ": ") + "AnthropometricMeasures." + field_and_value, rule, hint);
}

// Height and mass in range, the optional fields 0 or positive.
void CheckRanges(const AnthropometricMeasures& m, const std::string& where) {
  if (!(m.height > 0.5 && m.height < 2.5)) {
    const std::string slip = m.height >= 2.5 ? UnitSlip(m.height, 0.5, 2.5) : "";
    Fail(where, "height = " + Metres(m.height), "must be in (0.5, 2.5) m",
         slip.empty() ? "Give the standing height in metres" : slip);
  }
  if (!(m.mass > 10.0 && m.mass < 300.0)) {
    char value[32];
    std::snprintf(value, sizeof value, "%.4g kg", m.mass);
    Fail(where, std::string("mass = ") + value, "must be in (10, 300) kg", "Give the body mass in kilograms");
  }
  const std::pair<const char*, double> optional[] = {
      {"thigh_length", m.thigh_length}, {"shank_length", m.shank_length}, {"ankle_height", m.ankle_height},
      {"foot_length", m.foot_length},   {"foot_breadth", m.foot_breadth}, {"hip_width", m.hip_width},
      {"pelvis_girth", m.pelvis_girth}, {"thigh_girth", m.thigh_girth},   {"shank_girth", m.shank_girth},
  };
  for (const auto& [name, value] : optional) {
    // A length too long for the height gets the plausibility message of CheckAgainstHeight (cm or inches?).
    const bool girth = std::string(name).find("girth") != std::string::npos;
    if (!(value >= 0.0 && std::isfinite(value) && (value < 3.0 || !girth))) {
      Fail(where, std::string(name) + " = " + Metres(value), "must be 0 (derived) or a positive length below 3 m");
    }
  }
}

// Each measured length within [0.5, 2] x its proportion of the height.
void CheckAgainstHeight(const AnthropometricMeasures& m, const std::string& where) {
  const double h = m.height;
  const struct {
    const char* name;
    double value;
    double proportion;
  } lengths[] = {
      {"thigh_length", m.thigh_length, dc::kThighLength}, {"shank_length", m.shank_length, dc::kShankLength},
      {"ankle_height", m.ankle_height, dc::kAnkleHeight}, {"foot_length", m.foot_length, dc::kFootLength},
      {"foot_breadth", m.foot_breadth, dc::kFootBreadth}, {"hip_width", m.hip_width, kHipCentreFraction * dc::kHipBreadth},
  };
  for (const auto& l : lengths) {
    if (l.value == 0.0) continue;
    const double low = kLowFactor * l.proportion * h, high = kHighFactor * l.proportion * h;
    if (l.value < low || l.value > high) {
      char rule[160];
      std::snprintf(rule, sizeof rule, "[%g, %g] x %.4g x height %.4g m", kLowFactor, kHighFactor, l.proportion, h);
      Fail(where, std::string(l.name) + " = " + Metres(l.value),
           std::string(l.value < low ? "below " : "above ") + Metres(l.value < low ? low : high) +
               ", implausible for the height (expected " + Metres(low) + " to " + Metres(high) + ": " + rule +
               ", Drillis & Contini proportions)",
           l.value > high ? SlipHint(l.value, low, high) : "Check the measure (metres)");
    }
  }
}

// The measures against each other (derived ones at their proportion of the height): the hip height
// they add up to, the foot's breadth against its length, the girths.
void CheckAgainstEachOther(const AnthropometricMeasures& m, const std::string& where) {
  const AnthropometricMeasures r = m.Resolved();
  const double h = m.height;
  const double hip_height = r.thigh_length + r.shank_length + r.ankle_height;
  const double low = kHipHeightLowFactor * dc::kHipHeight * h, high = kHipHeightHighFactor * dc::kHipHeight * h;
  if (hip_height < low || hip_height > high) {
    Fail(where, "thigh_length + shank_length + ankle_height = " + Metres(hip_height),
         std::string("the hip height (derived ones at their proportion of the height) is ") +
             (hip_height < low ? "below " : "above ") + Metres(hip_height < low ? low : high) +
             ", implausible for the height " + Metres(h) + " (expected " + Metres(low) + " to " + Metres(high) +
             ": [0.7, 1.3] x 0.530 x height)",
         "Check the segment lengths, or the height");
  }
  if (r.foot_breadth >= r.foot_length) {
    Fail(where, "foot_breadth = " + Metres(r.foot_breadth),
         "must be below foot_length: foot_breadth " + Metres(r.foot_breadth) + " is not below foot_length " +
             Metres(r.foot_length) + " (derived ones at their proportion of the height)",
         "Were the two swapped?");
  }
  if (m.thigh_girth > 0 && m.pelvis_girth > 0 && m.thigh_girth >= m.pelvis_girth) {
    Fail(where, "thigh_girth = " + Metres(m.thigh_girth),
         "must be smaller than pelvis_girth (" + Metres(m.pelvis_girth) + ")");
  }
}

}  // namespace

void AnthropometricMeasures::Validate(const std::string& where) const {
  CheckRanges(*this, where);
  CheckAgainstHeight(*this, where);
  CheckAgainstEachOther(*this, where);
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

void VisitFields(AnthropometricMeasures& m, OptionVisitor& v) {
  v.Field({"height", "Standing height, m"}, &m.height);
  v.Field({"mass", "Body mass, kg"}, &m.mass);
  v.Field({"thigh_length", "Hip to knee joint centre, m (0: 0.245 x height)"}, &m.thigh_length);
  v.Field({"shank_length", "Knee to ankle joint centre, m (0: 0.246 x height)"}, &m.shank_length);
  v.Field({"ankle_height", "Ankle centre above the sole, m (0: 0.039 x height)"}, &m.ankle_height);
  v.Field({"foot_length", "Heel to toe tip, m (0: 0.152 x height)"}, &m.foot_length);
  v.Field({"foot_breadth", "Foot breadth, m (0: 0.055 x height)"}, &m.foot_breadth);
  v.Field({"hip_width", "Distance between hip joint centres, m (0: 0.52 x 0.191 x height)"}, &m.hip_width);
  v.Field({"pelvis_girth", "Hip circumference, m (0: from height and mass)"}, &m.pelvis_girth);
  v.Field({"thigh_girth", "Mid-thigh circumference, m (0: from height and mass)"}, &m.thigh_girth);
  v.Field({"shank_girth", "Calf circumference, m (0: from height and mass)"}, &m.shank_girth);
}

}  // namespace legtrack
