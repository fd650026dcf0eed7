#include "capture/trc.h"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <sstream>
#include <string_view>
#include <vector>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/text.h"

namespace legtrack {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A marker coordinate farther than this from the origin (after the unit is applied) is no position in a
// capture volume but a broken value.
constexpr double kMaxPlausibleCoordinateMetres = 1e4;

bool IsBlank(std::string_view s) { return TrimView(s).empty(); }

// Splits at runs of whitespace (no empty cells).
void SplitWords(std::string_view line, std::vector<std::string_view>* words) {
  words->clear();
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && IsSpace(line[i])) ++i;
    const size_t start = i;
    while (i < line.size() && !IsSpace(line[i])) ++i;
    if (i > start) words->push_back(line.substr(start, i - start));
  }
}

// Splits at every tab when the line has one (empty cells kept), else at runs of spaces.
void SplitCells(std::string_view line, std::vector<std::string_view>* cells) {
  cells->clear();
  if (line.find('\t') != std::string_view::npos) {
    size_t start = 0;
    while (true) {
      const size_t tab = line.find('\t', start);
      if (tab == std::string_view::npos) {
        cells->push_back(TrimView(line.substr(start)));
        break;
      }
      cells->push_back(TrimView(line.substr(start, tab - start)));
      start = tab + 1;
    }
    return;
  }
  SplitWords(line, cells);
}

// Parses a numeric cell; "nan" in any case and empty cells are gaps (NaN). False if not a number.
bool ParseCell(std::string_view cell, double* value) {
  if (cell.empty()) {
    *value = kNaN;
    return true;
  }
  const char* begin = cell.data();
  const char* end = cell.data() + cell.size();
  if (*begin == '+') ++begin;
  const auto result = std::from_chars(begin, end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

std::string Where(const std::filesystem::path& path, int line) {
  return path.string() + " line " + std::to_string(line);
}

}  // namespace

MarkerRecording ReadTrc(const std::filesystem::path& path, const TrcReadOptions& options) {
  return ParseTrc(ReadFileToString(path), path, options);
}

namespace {

// Lines 1-3 of a TRC: the PathFileType line, and the keys of line 2 with their values on line 3.
struct TrcHeader {
  std::filesystem::path source;
  std::string header_line;
  std::map<std::string, std::string> values;
  double rate = 0.0, frames = 0.0, markers = 0.0;
  std::string units_text;
  LengthUnit units = LengthUnit::kMetre;
  double metres_per_unit = 1.0;

  // The value of `key` (InputError when line 2 lacks the key or line 3 its value).
  std::string Require(const std::string& key) const {
    const auto it = values.find(key);
    if (it == values.end()) {
      ThrowInputError(Where(source, 2), "the TRC header has no '" + key + "' key",
                      "Line 2 must name DataRate, NumFrames, NumMarkers and Units");
    }
    if (it->second.empty()) {
      ThrowInputError(Where(source, 3), "the TRC header gives no value for '" + key + "'",
                      "Line 3 needs one value per key on line 2");
    }
    return it->second;
  }
  // The value of `key` as a finite number.
  double RequireNumber(const std::string& key) const {
    double v = 0.0;
    const std::string text_value = Require(key);
    if (!ParseDouble(text_value, &v) || !std::isfinite(v)) {
      ThrowInputError(Where(source, 3), key + " '" + text_value + "' is not a number");
    }
    return v;
  }
};

// Lines 1-3: PathFileType, then the header's keys and values (DataRate, NumFrames, NumMarkers, Units).
TrcHeader ReadTrcHeader(TextLines& lines, const std::filesystem::path& source) {
  std::string_view line;
  TrcHeader h;
  h.source = source;
  if (!lines.Next(&line) || TrimView(line).substr(0, 12) != "PathFileType") {
    ThrowInputError(Where(source, 1), "not a TRC file: the first line must start with 'PathFileType'",
                    "Check that this is an OpenSim .trc marker file");
  }
  h.header_line = std::string(TrimView(line));
  std::vector<std::string_view> keys;
  if (!lines.Next(&line)) ThrowInputError(Where(source, 2), "the file ends inside the TRC header");
  SplitWords(line, &keys);
  const std::vector<std::string> key_strings(keys.begin(), keys.end());
  if (!lines.Next(&line)) ThrowInputError(Where(source, 3), "the file ends inside the TRC header");
  std::vector<std::string_view> values;
  SplitWords(line, &values);
  for (size_t i = 0; i < key_strings.size(); ++i) {
    h.values[key_strings[i]] = i < values.size() ? std::string(values[i]) : std::string();
  }
  h.rate = h.RequireNumber("DataRate");
  if (!(h.rate > 0)) ThrowInputError(Where(source, 3), "DataRate must be positive, found " + h.Require("DataRate"));
  h.frames = h.RequireNumber("NumFrames");
  h.markers = h.RequireNumber("NumMarkers");
  h.units_text = h.Require("Units");
  h.units = StringToLengthUnit(h.units_text, Where(source, 3) + " (Units)");
  h.metres_per_unit = MetresPerUnit(h.units);
  return h;
}

// Line 4: the marker names after Frame# and Time (as many as NumMarkers); line 5: their X/Y/Z labels
// (counted only).
std::vector<std::string> ReadTrcMarkerNames(TextLines& lines, const TrcHeader& header) {
  const std::filesystem::path& source = header.source;
  std::string_view line;
  std::vector<std::string_view> cells;
  if (!lines.Next(&line)) ThrowInputError(Where(source, 4), "the file ends before the marker names");
  SplitCells(line, &cells);
  std::vector<std::string> names;
  std::vector<std::string_view> non_empty;
  for (auto c : cells) {
    if (!c.empty()) non_empty.push_back(c);
  }
  if (non_empty.size() < 2 || non_empty[0] != "Frame#" || non_empty[1] != "Time") {
    ThrowInputError(Where(source, 4), "expected 'Frame#' and 'Time' followed by the marker names",
                    "Line 4 of a TRC file names the columns");
  }
  for (size_t i = 2; i < non_empty.size(); ++i) names.emplace_back(non_empty[i]);
  if (static_cast<double>(names.size()) != header.markers) {
    ThrowInputError(Where(source, 4),
                    "line 4 names " + CountOf(names.size(), "marker") + " but NumMarkers on line 3 is " +
                        header.Require("NumMarkers"),
                    "The header and the name row disagree");
  }
  const int num_markers = static_cast<int>(names.size());
  if (!lines.Next(&line)) ThrowInputError(Where(source, 5), "the file ends before the X/Y/Z labels");
  SplitWords(line, &cells);
  if (static_cast<int>(cells.size()) != 3 * num_markers) {
    ThrowInputError(Where(source, 5),
                    "expected " + std::to_string(3 * num_markers) + " coordinate labels (X1 Y1 Z1 ...) for " +
                        CountOf(num_markers, "marker") + ", found " + std::to_string(cells.size()));
  }
  return names;
}

// The data rows as read: times, frame numbers, line numbers, coordinates (frame-major, 3 per
// marker, file units and axes).
struct TrcRows {
  std::vector<double> times;
  std::vector<int> frame_numbers;
  std::vector<int> line_numbers;  // of each data row, for the time order's message
  std::vector<double> coordinates;
};

// The number of cells of a data row that count (trailing empty ones beyond the expected dropped);
// InputError for a ragged row (a short one allowed at a marker boundary with allow_short_rows).
size_t RowCells(const std::vector<std::string_view>& cells, size_t expected_cells, int num_markers,
                const std::filesystem::path& source, int line_number, bool allow_short_rows) {
  size_t n = cells.size();
  while (n > expected_cells && cells[n - 1].empty()) --n;
  if (n > expected_cells) {
    ThrowInputError(Where(source, line_number), "ragged row: " + std::to_string(n) + " cells, expected " + std::to_string(expected_cells) +
                               " (Frame#, Time and X Y Z for each of " + CountOf(num_markers, "marker") + ")");
  }
  if (n < expected_cells) {
    const bool at_marker_boundary = n >= 2 && (n - 2) % 3 == 0;
    if (!at_marker_boundary || !allow_short_rows) {
      ThrowInputError(Where(source, line_number),
                      "ragged row: " + std::to_string(n) + " cells, expected " + std::to_string(expected_cells) +
                          " (Frame#, Time and X Y Z for each of " + CountOf(num_markers, "marker") + ")",
                      at_marker_boundary ? "Set allow_short_rows to read the markers left out as missing"
                                         : "A marker's X Y Z triple is cut short");
    }
  }
  return n;
}

// A data row's Frame# and Time cells; the time must follow the previous row's.
void ReadRowFrameAndTime(const std::vector<std::string_view>& cells, const std::filesystem::path& source,
                         int line_number, TrcRows* rows) {
  double frame_number = 0.0;
  if (!ParseCell(cells[0], &frame_number) || !(std::fabs(frame_number) < 2e9)) {
    ThrowInputError(Where(source, line_number) + ", column 1 (Frame#)", "'" + std::string(cells[0]) + "' is not a frame number");
  }
  double time = 0.0;
  if (!ParseCell(cells[1], &time) || !std::isfinite(time)) {
    ThrowInputError(Where(source, line_number) + ", column 2 (Time)", "'" + std::string(cells[1]) + "' is not a time");
  }
  if (!rows->times.empty() && !(time > rows->times.back())) {
    ThrowInputError(Where(source, line_number) + ", column 2 (Time)",
                    "time " + std::string(cells[1]) + " s does not follow the time " + FormatDouble(rows->times.back()) +
                        " s of line " + std::to_string(rows->line_numbers.back()) + " (" +
                        (time == rows->times.back() ? "repeated" : "running backwards") + ")",
                    "The Time column must increase from row to row: the rows may be out of order, or two "
                    "recordings pasted together");
  }
  rows->line_numbers.push_back(line_number);
  rows->frame_numbers.push_back(static_cast<int>(std::lround(frame_number)));
  rows->times.push_back(time);
}

// The place of coordinate cell j of a data row: file:line, its column and marker axis.
std::string CoordinateCellPlace(const std::filesystem::path& source, int line_number, size_t j,
                                const std::vector<std::string>& names) {
  const int marker = static_cast<int>((j - 2) / 3);
  return Where(source, line_number) + ", column " + std::to_string(j + 1) + " (" + names[marker] + " " + "XYZ"[(j - 2) % 3] + ")";
}

// A data row's coordinates (cells 2 .. expected_cells - 1; those past the n read are gaps): a number
// or a gap, finite and of a plausible size.
void ReadRowCoordinates(const std::vector<std::string_view>& cells, size_t n, size_t expected_cells,
                        const std::vector<std::string>& names, const TrcHeader& header, int line_number,
                        TrcRows* rows) {
  const std::filesystem::path& source = header.source;
  const double scale = header.metres_per_unit;
  for (size_t j = 2; j < expected_cells; ++j) {
    double v = kNaN;
    const bool number = j >= n || ParseCell(cells[j], &v);
    if (!number || std::isinf(v)) {
      const std::string cell(cells[j]);
      ThrowInputError(CoordinateCellPlace(source, line_number, j, names),
                      "'" + cell + "' is not " + (number ? "a finite coordinate" : "a number"),
                      number ? "A TRC marks a gap with an empty cell or NaN; an infinite value is a broken export "
                               "(write NaN there if the sample is missing)"
                             : "");
    }
    if (std::fabs(v * scale) > kMaxPlausibleCoordinateMetres) {
      const std::string cell(cells[j]);
      ThrowInputError(CoordinateCellPlace(source, line_number, j, names),
                      "coordinate '" + cell + "' (" + header.units_text + ") is " + FormatDouble(v * scale) +
                          " m, beyond +-" + FormatDouble(kMaxPlausibleCoordinateMetres) + " m: not a marker position",
                      "Check the Units on line 3 and this cell (a broken export); write NaN there if the sample "
                      "is missing");
    }
    rows->coordinates.push_back(v);
  }
}

// The data rows after line 5 (blank lines skipped), each checked.
TrcRows ReadTrcRows(TextLines& lines, const TrcHeader& header, const std::vector<std::string>& names,
                    const TrcReadOptions& options) {
  const int num_markers = static_cast<int>(names.size());
  const size_t expected_cells = 2 + 3 * static_cast<size_t>(num_markers);
  TrcRows rows;
  const int reserve = header.frames > 0 && header.frames < 1e7 ? static_cast<int>(header.frames) : 0;
  rows.times.reserve(reserve);
  rows.frame_numbers.reserve(reserve);
  rows.coordinates.reserve(static_cast<size_t>(reserve) * 3 * num_markers);
  std::string_view line;
  std::vector<std::string_view> cells;
  while (lines.Next(&line)) {
    if (IsBlank(line)) continue;
    const int line_number = lines.line_number();
    SplitCells(line, &cells);
    const size_t n = RowCells(cells, expected_cells, num_markers, header.source, line_number, options.allow_short_rows);
    ReadRowFrameAndTime(cells, header.source, line_number, &rows);
    ReadRowCoordinates(cells, n, expected_cells, names, header, line_number, &rows);
  }
  return rows;
}

}  // namespace

MarkerRecording ParseTrc(std::string_view text, const std::filesystem::path& source, const TrcReadOptions& options) {
  TextLines lines(text);
  const TrcHeader header = ReadTrcHeader(lines, source);
  const std::vector<std::string> names = ReadTrcMarkerNames(lines, header);
  const int num_markers = static_cast<int>(names.size());
  const TrcRows rows = ReadTrcRows(lines, header, names, options);
  const int num_frames = static_cast<int>(rows.times.size());
  if (options.require_header_frame_count && static_cast<double>(num_frames) != header.frames) {
    ThrowInputError(source.string(),
                    "the header says NumFrames " + header.Require("NumFrames") + " but the file has " +
                        CountOf(num_frames, "data row"),
                    "A short file is usually a truncated copy: export it again; if the rows are all there, "
                    "correct NumFrames on line 3 to " + std::to_string(num_frames));
  }
  const UpAxis up = options.up_axis == UpAxis::kAuto ? UpAxis::kY : options.up_axis;
  const Eigen::Matrix3d world_from_file = WorldFromFileAxes(up);
  const double scale = header.metres_per_unit;

  MarkerRecording recording(names, header.rate, num_frames, source);
  recording.set_source_format(RecordingFormat::kTrc);
  recording.set_source_units(header.units);
  recording.set_source_up_axis(up);
  recording.mutable_metadata()["trc.header"] = header.header_line;
  for (const auto& [key, value] : header.values) recording.mutable_metadata()["trc." + key] = value;
  for (int f = 0; f < num_frames; ++f) {
    recording.SetTime(f, rows.times[f]);
    recording.SetFrameNumber(f, rows.frame_numbers[f]);
    const double* row = rows.coordinates.data() + static_cast<size_t>(f) * 3 * num_markers;
    for (int m = 0; m < num_markers; ++m) {
      const Eigen::Vector3d p(row[3 * m], row[3 * m + 1], row[3 * m + 2]);
      recording.SetPosition(f, m, world_from_file * (p * scale));  // NaN anywhere -> missing sample
    }
  }
  return recording;
}

namespace {

void AppendNumber(std::string* out, double value, int decimals) {
  if (!std::isfinite(value)) {
    *out += "NaN";
    return;
  }
  if (decimals < 0) {
    char buffer[64];
    const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
    out->append(buffer, result.ptr);
    return;
  }
  char buffer[400];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value, std::chars_format::fixed, decimals);
  out->append(buffer, result.ptr);
}

}  // namespace

void WriteTrc(const std::filesystem::path& path, const MarkerRecording& recording, const TrcWriteOptions& options) {
  const std::string where = path.string();
  if (!(recording.frame_rate() > 0) || !std::isfinite(recording.frame_rate())) {
    ThrowInputError(where, "cannot write a TRC with frame rate " + FormatDouble(recording.frame_rate()),
                    "The frame rate must be positive and finite");
  }
  if (options.decimals < -1 || options.decimals > 17) {
    ThrowInputError(where, "decimals " + std::to_string(options.decimals) + " is out of range",
                    "Use -1 (shortest exact) or 0..17");
  }
  for (const auto& name : recording.marker_names()) {
    if (name.find_first_of("\t\r\n") != std::string::npos || TrimView(name) != name || name.empty()) {
      ThrowInputError(where, "marker name '" + name + "' cannot be written to a TRC file",
                      "Names must be non-empty, without tabs, newlines or surrounding spaces");
    }
  }
  for (int f = 0; f < recording.NumFrames(); ++f) {
    if (!std::isfinite(recording.Time(f))) {
      ThrowInputError(where, "frame " + std::to_string(f) + " has a non-finite time", "Every frame needs a time");
    }
  }

  const UpAxis up = options.up_axis == UpAxis::kAuto ? UpAxis::kY : options.up_axis;
  const Eigen::Matrix3d file_from_world = WorldFromFileAxes(up).transpose();
  const double per_metre = 1.0 / MetresPerUnit(options.units);
  const int num_frames = recording.NumFrames();
  const int num_markers = recording.NumMarkers();
  const std::string rate = FormatDouble(recording.frame_rate());
  const int first_frame = num_frames > 0 ? recording.frame_numbers()[0] : 1;

  std::string out;
  out.reserve(256 + static_cast<size_t>(num_frames) * (16 + 36 * num_markers));
  out += "PathFileType\t4\t(X/Y/Z)\t" + path.filename().string() + "\n";
  out += "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  out += rate + "\t" + rate + "\t" + std::to_string(num_frames) + "\t" + std::to_string(num_markers) + "\t" +
         LengthUnitToString(options.units) + "\t" + rate + "\t" + std::to_string(first_frame) + "\t" +
         std::to_string(num_frames) + "\n";
  out += "Frame#\tTime";
  for (const auto& name : recording.marker_names()) out += "\t" + name + "\t\t";
  out += "\n\t";
  for (int m = 1; m <= num_markers; ++m) {
    const std::string k = std::to_string(m);
    out += "\tX" + k + "\tY" + k + "\tZ" + k;
  }
  out += "\n\n";
  for (int f = 0; f < num_frames; ++f) {
    out += std::to_string(recording.frame_numbers()[f]);
    out += '\t';
    AppendNumber(&out, recording.Time(f), options.decimals);
    for (int m = 0; m < num_markers; ++m) {
      const bool valid = recording.IsValid(f, m);
      const Eigen::Vector3d p = valid ? Eigen::Vector3d(file_from_world * recording.Position(f, m) * per_metre)
                                      : Eigen::Vector3d::Constant(kNaN);
      for (int k = 0; k < 3; ++k) {
        out += '\t';
        AppendNumber(&out, p[k], options.decimals);
      }
    }
    out += '\n';
  }
  WriteFileAtomically(path, out);
}

}  // namespace legtrack
