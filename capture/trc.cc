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

MarkerRecording ParseTrc(std::string_view text, const std::filesystem::path& source, const TrcReadOptions& options) {
  TextLines lines(text);
  std::string_view line;
  std::vector<std::string_view> cells;

  // Line 1: PathFileType.
  if (!lines.Next(&line) || TrimView(line).substr(0, 12) != "PathFileType") {
    ThrowInputError(Where(source, 1), "not a TRC file: the first line must start with 'PathFileType'",
                    "Check that this is an OpenSim .trc marker file");
  }
  const std::string header_line(TrimView(line));

  // Lines 2 and 3: keys and values.
  std::vector<std::string_view> keys;
  if (!lines.Next(&line)) ThrowInputError(Where(source, 2), "the file ends inside the TRC header");
  SplitWords(line, &keys);
  const std::vector<std::string> key_strings(keys.begin(), keys.end());
  if (!lines.Next(&line)) ThrowInputError(Where(source, 3), "the file ends inside the TRC header");
  std::vector<std::string_view> values;
  SplitWords(line, &values);
  std::map<std::string, std::string> header;
  for (size_t i = 0; i < key_strings.size(); ++i) {
    header[key_strings[i]] = i < values.size() ? std::string(values[i]) : std::string();
  }
  auto require = [&](const std::string& key) -> std::string {
    const auto it = header.find(key);
    if (it == header.end()) {
      ThrowInputError(Where(source, 2), "the TRC header has no '" + key + "' key",
                      "Line 2 must name DataRate, NumFrames, NumMarkers and Units");
    }
    if (it->second.empty()) {
      ThrowInputError(Where(source, 3), "the TRC header gives no value for '" + key + "'",
                      "Line 3 needs one value per key on line 2");
    }
    return it->second;
  };
  auto require_number = [&](const std::string& key) {
    double v = 0.0;
    const std::string text_value = require(key);
    if (!ParseDouble(text_value, &v) || !std::isfinite(v)) {
      ThrowInputError(Where(source, 3), key + " '" + text_value + "' is not a number");
    }
    return v;
  };
  const double rate = require_number("DataRate");
  if (!(rate > 0)) ThrowInputError(Where(source, 3), "DataRate must be positive, found " + require("DataRate"));
  const double header_frames = require_number("NumFrames");
  const double header_markers = require_number("NumMarkers");
  const std::string units_text = require("Units");
  const LengthUnit units = StringToLengthUnit(units_text, Where(source, 3) + " (Units)");

  // Line 4: marker names.
  if (!lines.Next(&line)) ThrowInputError(Where(source, 4), "the file ends before the marker names");
  SplitCells(line, &cells);
  std::vector<std::string> names;
  {
    std::vector<std::string_view> non_empty;
    for (auto c : cells) {
      if (!c.empty()) non_empty.push_back(c);
    }
    if (non_empty.size() < 2 || non_empty[0] != "Frame#" || non_empty[1] != "Time") {
      ThrowInputError(Where(source, 4), "expected 'Frame#' and 'Time' followed by the marker names",
                      "Line 4 of a TRC file names the columns");
    }
    for (size_t i = 2; i < non_empty.size(); ++i) names.emplace_back(non_empty[i]);
  }
  if (static_cast<double>(names.size()) != header_markers) {
    ThrowInputError(Where(source, 4),
                    "line 4 names " + CountOf(names.size(), "marker") + " but NumMarkers on line 3 is " +
                        require("NumMarkers"),
                    "The header and the name row disagree");
  }
  const int num_markers = static_cast<int>(names.size());

  // Line 5: X1 Y1 Z1 ... (counted only).
  if (!lines.Next(&line)) ThrowInputError(Where(source, 5), "the file ends before the X/Y/Z labels");
  SplitWords(line, &cells);
  if (static_cast<int>(cells.size()) != 3 * num_markers) {
    ThrowInputError(Where(source, 5),
                    "expected " + std::to_string(3 * num_markers) + " coordinate labels (X1 Y1 Z1 ...) for " +
                        CountOf(num_markers, "marker") + ", found " + std::to_string(cells.size()));
  }

  // Data rows.
  const size_t expected_cells = 2 + 3 * static_cast<size_t>(num_markers);
  const double scale = MetresPerUnit(units);
  std::vector<double> times;
  std::vector<int> frame_numbers;
  std::vector<int> line_numbers;  // of each data row, for the time order's message
  std::vector<double> coordinates;  // frame-major, 3 per marker, file units and axes
  const int reserve = header_frames > 0 && header_frames < 1e7 ? static_cast<int>(header_frames) : 0;
  times.reserve(reserve);
  frame_numbers.reserve(reserve);
  coordinates.reserve(static_cast<size_t>(reserve) * 3 * num_markers);
  while (lines.Next(&line)) {
    if (IsBlank(line)) continue;
    const int line_number = lines.line_number();
    SplitCells(line, &cells);
    size_t n = cells.size();
    while (n > expected_cells && cells[n - 1].empty()) --n;
    if (n > expected_cells) {
      ThrowInputError(Where(source, line_number),
                      "ragged row: " + std::to_string(n) + " cells, expected " + std::to_string(expected_cells) +
                          " (Frame#, Time and X Y Z for each of " + CountOf(num_markers, "marker") + ")");
    }
    if (n < expected_cells) {
      const bool at_marker_boundary = n >= 2 && (n - 2) % 3 == 0;
      if (!at_marker_boundary || !options.allow_short_rows) {
        ThrowInputError(Where(source, line_number),
                        "ragged row: " + std::to_string(n) + " cells, expected " + std::to_string(expected_cells) +
                            " (Frame#, Time and X Y Z for each of " + CountOf(num_markers, "marker") + ")",
                        at_marker_boundary ? "Set allow_short_rows to read the markers left out as missing"
                                           : "A marker's X Y Z triple is cut short");
      }
    }
    double frame_number = 0.0;
    if (!ParseCell(cells[0], &frame_number) || !(std::fabs(frame_number) < 2e9)) {
      ThrowInputError(Where(source, line_number) + ", column 1 (Frame#)",
                      "'" + std::string(cells[0]) + "' is not a frame number");
    }
    double time = 0.0;
    if (!ParseCell(cells[1], &time) || !std::isfinite(time)) {
      ThrowInputError(Where(source, line_number) + ", column 2 (Time)", "'" + std::string(cells[1]) + "' is not a time");
    }
    if (!times.empty() && !(time > times.back())) {
      ThrowInputError(Where(source, line_number) + ", column 2 (Time)",
                      "time " + std::string(cells[1]) + " s does not follow the time " + FormatDouble(times.back()) +
                          " s of line " + std::to_string(line_numbers.back()) + " (" +
                          (time == times.back() ? "repeated" : "running backwards") + ")",
                      "The Time column must increase from row to row: the rows may be out of order, or two "
                      "recordings pasted together");
    }
    line_numbers.push_back(line_number);
    frame_numbers.push_back(static_cast<int>(std::lround(frame_number)));
    times.push_back(time);
    for (size_t j = 2; j < expected_cells; ++j) {
      double v = kNaN;
      const bool number = j >= n || ParseCell(cells[j], &v);
      if (!number || std::isinf(v)) {
        const int marker = static_cast<int>((j - 2) / 3);
        ThrowInputError(Where(source, line_number) + ", column " + std::to_string(j + 1) + " (" + names[marker] + " " +
                            "XYZ"[(j - 2) % 3] + ")",
                        "'" + std::string(cells[j]) + "' is not " + (number ? "a finite coordinate" : "a number"),
                        number ? "A TRC marks a gap with an empty cell or NaN; an infinite value is a broken export "
                                 "(write NaN there if the sample is missing)"
                               : "");
      }
      if (std::fabs(v * scale) > kMaxPlausibleCoordinateMetres) {
        const int marker = static_cast<int>((j - 2) / 3);
        ThrowInputError(Where(source, line_number) + ", column " + std::to_string(j + 1) + " (" + names[marker] + " " +
                            "XYZ"[(j - 2) % 3] + ")",
                        "coordinate '" + std::string(cells[j]) + "' (" + units_text + ") is " + FormatDouble(v * scale) +
                            " m, beyond +-" + FormatDouble(kMaxPlausibleCoordinateMetres) +
                            " m: not a marker position",
                        "Check the Units on line 3 and this cell (a broken export); write NaN there if the sample "
                        "is missing");
      }
      coordinates.push_back(v);
    }
  }
  const int num_frames = static_cast<int>(times.size());
  if (options.require_header_frame_count && static_cast<double>(num_frames) != header_frames) {
    ThrowInputError(source.string(),
                    "the header says NumFrames " + require("NumFrames") + " but the file has " +
                        CountOf(num_frames, "data row"),
                    "A short file is usually a truncated copy: export it again; if the rows are all there, "
                    "correct NumFrames on line 3 to " + std::to_string(num_frames));
  }
  const UpAxis up = options.up_axis == UpAxis::kAuto ? UpAxis::kY : options.up_axis;
  const Eigen::Matrix3d world_from_file = WorldFromFileAxes(up);

  MarkerRecording recording(names, rate, num_frames, source);
  recording.set_source_format(RecordingFormat::kTrc);
  recording.set_source_units(units);
  recording.set_source_up_axis(up);
  recording.mutable_metadata()["trc.header"] = header_line;
  for (const auto& [key, value] : header) recording.mutable_metadata()["trc." + key] = value;
  for (int f = 0; f < num_frames; ++f) {
    recording.SetTime(f, times[f]);
    recording.SetFrameNumber(f, frame_numbers[f]);
    const double* row = coordinates.data() + static_cast<size_t>(f) * 3 * num_markers;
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
