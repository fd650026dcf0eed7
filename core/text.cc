#include "core/text.h"

#include <cstdio>

#include <cctype>
#include <utility>

namespace legtrack {

std::string_view TrimView(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string FormatFixed(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals < 0 ? 0 : decimals, value);
  return text;
}

std::vector<std::string> SplitTrimmed(std::string_view line, char delimiter) {
  std::vector<std::string> fields;
  size_t start = 0;
  while (true) {
    const size_t end = line.find(delimiter, start);
    if (end == std::string_view::npos) {
      // std::getline semantics of the former reader: no last field after a trailing delimiter
      // unless asked for below, and none for an empty line.
      if (start < line.size()) fields.push_back(Trim(line.substr(start)));
      break;
    }
    fields.push_back(Trim(line.substr(start, end - start)));
    start = end + 1;
  }
  if (!line.empty() && line.back() == delimiter) fields.emplace_back();
  return fields;
}

std::vector<std::string> SplitTabsOrWhitespace(std::string_view line) {
  std::vector<std::string> fields;
  if (line.find('\t') != std::string_view::npos) {
    size_t start = 0;
    while (start <= line.size()) {
      size_t end = line.find('\t', start);
      if (end == std::string_view::npos) end = line.size();
      const std::string_view field = TrimView(line.substr(start, end - start));
      if (!field.empty()) fields.emplace_back(field);
      start = end + 1;
    }
    return fields;
  }
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    const size_t start = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    if (i > start) fields.emplace_back(line.substr(start, i - start));
  }
  return fields;
}

std::string Join(const std::vector<std::string>& parts, std::string_view separator) {
  return Join(parts, separator, [](const std::string& part) -> const std::string& { return part; });
}

namespace text_internal {

std::string CountOfNumber(std::string number, bool one, std::string_view singular, std::string_view plural) {
  std::string out = std::move(number) + " ";
  if (one) return out.append(singular);
  if (plural.empty()) return out.append(singular).append("s");
  return out.append(plural);
}

}  // namespace text_internal

}  // namespace legtrack
