// Plausibility of joint angles read from files: a file in degrees read as radians, or a value such as
// 1e300, is named with the measured value and the likely cause instead of being posed or put into a
// prior. Header-only.
#pragma once

#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>

#include "core/csv.h"
#include "core/error.h"

namespace legtrack {

// No joint of the leg turns beyond half a turn: a joint angle beyond this (radians) is a file in
// degrees read as radians, or not an angle at all.
inline constexpr double kMaxPlausibleJointAngle = 3.141592653589793;

// "4,314 degrees" for 75.3 rad (whole degrees, thousands grouped; "1.7e+302 degrees" beyond 1e15).
inline std::string FormatDegrees(double radians) {
  const double degrees = radians * 180.0 / kMaxPlausibleJointAngle;
  char text[64];
  if (!std::isfinite(degrees) || std::abs(degrees) >= 1e15) {
    std::snprintf(text, sizeof text, "%.2g degrees", degrees);
    return text;
  }
  std::snprintf(text, sizeof text, "%.0f", std::abs(degrees));
  const std::string digits = text;
  std::string grouped;
  for (size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) grouped += ',';
    grouped += digits[i];
  }
  return (degrees < 0 && grouped != "0" ? "-" : "") + grouped + " degrees";
}

// Throws InputError at `where` (e.g. "angles.csv line 12, column 'hip_flexion_r'") when `radians` is
// beyond kMaxPlausibleJointAngle or not finite: "hip_flexion_r reaches 75.3: that is 4,314 degrees
// read as radians, and no leg joint turns beyond 180 degrees", with the likely cause (a file in
// degrees, for values up to 360) and `hint` (what else to do in this file's format) added.
inline void CheckPlausibleJointAngle(const std::string& where, std::string_view joint, double radians,
                                     const std::string& hint = "") {
  if (std::abs(radians) <= kMaxPlausibleJointAngle) return;
  const std::string name(joint);
  if (!std::isfinite(radians)) {
    ThrowInputError(where, name + " is " + FormatDouble(radians) + ", not a joint angle", "Give finite angles in radians");
  }
  std::string advice = std::abs(radians) <= 360.0
                           ? "The file is probably in degrees: convert it to radians (x pi/180)"
                           : "This is not a joint angle in radians: check the column and the file's units";
  if (!hint.empty()) advice += ", or " + hint;
  ThrowInputError(where,
                  name + " reaches " + FormatDouble(radians) + ": that is " + FormatDegrees(radians) +
                      " read as radians, and no leg joint turns beyond 180 degrees",
                  advice);
}

}  // namespace legtrack
