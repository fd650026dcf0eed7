// Small text helpers shared by the readers of text formats (CSV, OpenSim storage, TRC, marker
// sets, training sets): trimming, case folding and field splitting. Written by hand because the
// standard library has none of them and they are a few lines each; no allocation beyond the result.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace legtrack {

// True for ' ', '\t', '\r', '\n', '\f', '\v'.
inline bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v'; }

// `s` without leading and trailing whitespace (a view into `s`).
std::string_view TrimView(std::string_view s);
// The same as a string.
inline std::string Trim(std::string_view s) { return std::string(TrimView(s)); }

// ASCII lower case.
std::string Lower(std::string s);

// Splits at `delimiter`, trimming each field; a trailing delimiter gives a last empty field.
std::vector<std::string> SplitTrimmed(std::string_view line, char delimiter);

// Splits on tabs when the line holds any (empty fields dropped), else on runs of whitespace: the
// layout of OpenSim storage and TRC headers, whose labels may hold spaces only when tab-separated.
std::vector<std::string> SplitTabsOrWhitespace(std::string_view line);

}  // namespace legtrack
