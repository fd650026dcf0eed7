// One table of names per enum class, giving both directions of its string converters (STYLE.md:
// every enum with XToString / StringToX, as Ceres' types.h pairs them) and the list of valid names for
// the error message, so that each name is written once:
//
//   constexpr EnumName<CullMode> kCullModeNames[] = {
//       {CullMode::kNone, "none"}, {CullMode::kBack, "back"}, {CullMode::kFront, "front"}};
//   const char* CullModeToString(CullMode mode) { return EnumToName(kCullModeNames, mode); }
//   CullMode StringToCullMode(const std::string& name, const std::string& where) {
//     return EnumFromName(kCullModeNames, name, where, "cull mode");
//   }
//
// The first entry of a value is its name (what XToString returns and files are written with); later
// entries of the same value are aliases that parsing accepts as well (e.g. "millimetres" for "mm").
// An entry may carry a short meaning, shown beside the name in the list of valid names.
#pragma once

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "core/error.h"

namespace legtrack {

template <typename Enum>
struct EnumName {
  Enum value;
  const char* name;
  const char* meaning = nullptr;  // optional, for the list of valid names: "floor (z up, floor at z = 0)"
};

// The name of `value` (its first entry); "unknown" for a value the table lacks (a cast integer).
template <typename Enum, std::size_t N>
constexpr const char* EnumToName(const EnumName<Enum> (&table)[N], Enum value) {
  for (const EnumName<Enum>& entry : table) {
    if (entry.value == value) return entry.name;
  }
  return "unknown";
}

// The value whose name or alias is `name` (exact, case-sensitive); nullopt when none is.
template <typename Enum, std::size_t N>
constexpr std::optional<Enum> FindEnumByName(const EnumName<Enum> (&table)[N], std::string_view name) {
  for (const EnumName<Enum>& entry : table) {
    if (name == entry.name) return entry.value;
  }
  return std::nullopt;
}

// The valid names, comma separated, each value once by its first entry (aliases are not listed),
// with its meaning in parentheses when it has one: "none, back, front".
template <typename Enum, std::size_t N>
std::string EnumNameList(const EnumName<Enum> (&table)[N]) {
  std::string out;
  for (std::size_t i = 0; i < N; ++i) {
    bool first = true;
    for (std::size_t j = 0; j < i; ++j) first = first && !(table[j].value == table[i].value);
    if (!first) continue;
    if (!out.empty()) out += ", ";
    out += table[i].name;
    if (table[i].meaning != nullptr) out += std::string(" (") + table[i].meaning + ")";
  }
  return out;
}

// The value named `name`, or InputError "<where>: unknown <what> '<name>'. Use one of: <list>" (the
// documented shape of bad-input messages: where, the value, what is expected). `where` names the
// file position or field (YamlMap::Where, a command-line flag); `what` the kind of value in words.
template <typename Enum, std::size_t N>
Enum EnumFromName(const EnumName<Enum> (&table)[N], const std::string& name, const std::string& where,
                  const std::string& what) {
  if (const std::optional<Enum> value = FindEnumByName(table, name)) return *value;
  ThrowInputError(where, "unknown " + what + " '" + name + "'", "Use one of: " + EnumNameList(table));
}

}  // namespace legtrack
