// Small text helpers shared by the readers of text formats (CSV, OpenSim storage, TRC, marker
// sets, training sets) and by the messages that list names or count things: trimming, case folding,
// field splitting, joining and counted nouns. Written by hand because the standard library has none of them and they are a
// few lines each; no allocation beyond the result.
#pragma once

#include <string>
#include <string_view>
#include <type_traits>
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

// `value` with `decimals` digits after the point (printf's "%.*f"; decimals < 0 count as 0).
std::string FormatFixed(double value, int decimals);

// Splits at `delimiter`, trimming each field; a trailing delimiter gives a last empty field.
std::vector<std::string> SplitTrimmed(std::string_view line, char delimiter);

// Splits on tabs when the line holds any (empty fields dropped), else on runs of whitespace: the
// layout of OpenSim storage and TRC headers, whose labels may hold spaces only when tab-separated.
std::vector<std::string> SplitTabsOrWhitespace(std::string_view line);

// Walks the lines of a whole text (a file read once, so that its hash and its parse see the same bytes),
// keeping the 1-based number of the line last returned: no '\n', a '\r' before it dropped, no empty last
// line after a final '\n' (std::getline's lines, '\r' stripped). Views into `text`, which must outlive it.
class TextLines {
 public:
  explicit TextLines(std::string_view text) : text_(text) {}
  // The next line into `line`; false at the end.
  bool Next(std::string_view* line) {
    if (pos_ >= text_.size()) return false;
    const size_t end = text_.find('\n', pos_);
    const size_t stop = end == std::string_view::npos ? text_.size() : end;
    *line = text_.substr(pos_, stop - pos_);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos_ = stop + 1;
    ++line_number_;
    return true;
  }
  int line_number() const { return line_number_; }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  int line_number_ = 0;
};

// `parts` with `separator` between them (none before the first or after the last): the lists of names
// in error messages and hints. Join({"a", "", "b"}) is "a, , b"; Join({}) is "".
std::string Join(const std::vector<std::string>& parts, std::string_view separator = ", ");

// The same for the texts `text(item)` of the items of a range, e.g. the camera names of a rig:
// Join(rig.cameras, ", ", [](const Camera& c) { return c.name; }).
template <typename Range, typename ToText>
std::string Join(const Range& items, std::string_view separator, ToText&& text) {
  std::string out;
  bool first = true;
  for (const auto& item : items) {
    if (!first) out += separator;
    out += text(item);
    first = false;
  }
  return out;
}

// `count` and the noun in the number it takes, for the counts of terminal lines and error messages:
// CountOf(1, "marker") is "1 marker", CountOf(0, "marker") and CountOf(2, "marker") are "0 markers"
// and "2 markers"; `plural` where adding "s" is wrong (CountOf(n, "axis", "axes")).
// Takes any integer type (int, size_t, Eigen::Index, ...), so container sizes need no cast.
template <typename Integer, typename = std::enable_if_t<std::is_integral_v<Integer> && !std::is_same_v<Integer, bool>>>
std::string CountOf(Integer count, std::string_view singular, std::string_view plural = {});

namespace text_internal {
// CountOf's body: `number` is the count in decimal, `one` whether it is 1.
std::string CountOfNumber(std::string number, bool one, std::string_view singular, std::string_view plural);
}  // namespace text_internal

template <typename Integer, typename>
std::string CountOf(Integer count, std::string_view singular, std::string_view plural) {
  return text_internal::CountOfNumber(std::to_string(count), count == 1, singular, plural);
}

}  // namespace legtrack
