// OpenSim storage files (.mot, .sto): the header (name, key=value lines such as inDegrees, nRows,
// nColumns, version, free text), `endheader`, a row of column labels and a numeric table. The reader
// keeps the key=value lines and the free text apart (header_entries, header_text).
//
// Both the old format (version=1, free text in the header, labels like `knee_angle_r`) and the
// version-3 format written by OpenSim 4 (labels like `/jointset/walker_knee_r/knee_angle_r/value`)
// are read. Columns are tab- or space-separated. Values are stored as they are in the file: a reader
// converts rotational coordinates with `in_degrees`, since the file does not say which columns are
// rotations (translations are always metres).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace legtrack {

// The header line legtrack's own .mot files carry (model/motion_io.h WriteMotionMot; every version
// has written it): a free-text header line that starts with this says the file holds legtrack's
// joint names and signs (knee flexion positive), so a reader needs no guess of the source model.
// OpenSim ignores free header text.
inline constexpr std::string_view kLegtrackMotionMarker = "Written by legtrack.";

struct OpenSimStorage {
  std::filesystem::path source;  // file it was read from (for messages); empty when built in memory
  std::string name;              // first header line (e.g. "Coordinates")
  // Every `key=value` header line in file order, including inDegrees, nRows, nColumns, version.
  std::vector<std::pair<std::string, std::string>> header_entries;
  // The header's other lines in file order, trimmed, blank ones left out: free text (descriptions,
  // units) and lines whose part before '=' is not a key (contains a space).
  std::vector<std::string> header_text;
  // inDegrees=yes: rotational values are degrees; no: radians. A file without the key is radians
  // (OpenSim's default) and has_in_degrees_key is false.
  bool in_degrees = false;
  bool has_in_degrees_key = false;
  std::vector<std::string> column_labels;  // as in the file, first is normally "time"
  std::vector<std::vector<double>> rows;   // rows[i][j]: row i, column j (file units)
  std::vector<int> line_numbers;           // 1-based file line of each row

  // Index of the column whose label is `name`, or whose coordinate name is `name` (for version-3
  // labels `/jointset/<joint>/<name>/value`), or -1. Columns ending in /speed are never matched.
  int ColumnIndex(const std::string& name) const;
  // The value of a header key, or "" when absent.
  std::string HeaderValue(const std::string& key) const;
  size_t NumRows() const { return rows.size(); }
  // True when a header_text line starts with kLegtrackMotionMarker (a file legtrack wrote).
  bool WrittenByLegtrack() const;
};

// The coordinate name of a column label: "knee_angle_r" for "knee_angle_r" and for
// "/jointset/walker_knee_r/knee_angle_r/value"; "" for "/.../speed" and other state variables.
std::string OpenSimCoordinateName(const std::string& label);

// Reads a .mot/.sto file. InputError (naming file and line, or column) for: unreadable file, no
// `endheader`, inDegrees other than yes/no, no label row, duplicate labels, a row whose number of
// values differs from the number of labels, a value that is not a number (NaN/empty cells too), and
// nRows that disagrees with the table (a truncated file). An nColumns mismatch only warns.
OpenSimStorage ReadOpenSimStorage(const std::filesystem::path& path);
// The same from a file's text already read (ReadOpenSimStorage reads the file once and calls this), e.g.
// to hash the very bytes parsed; `source` names the data in messages and becomes storage.source.
OpenSimStorage ParseOpenSimStorage(std::string_view text, const std::filesystem::path& source);

// Writes an OpenSim .mot (version=1 header with nRows, nColumns, inDegrees, endheader, tab-separated
// labels and rows, full double precision), atomically. `rows` are written as given: convert
// rotations to degrees before calling when in_degrees is true. Every row must have labels.size()
// values (checked).
// `description`: free text written into the header before endheader (OpenSim ignores it; the reader
// keeps it in header_text), e.g. the units and sign conventions; empty for none. Only legtrack's own
// motions start it with kLegtrackMotionMarker (WriteMotionMot).
void WriteOpenSimMotion(const std::filesystem::path& path, const std::string& name,
                        const std::vector<std::string>& column_labels,
                        const std::vector<std::vector<double>>& rows, bool in_degrees,
                        const std::string& description = "");

}  // namespace legtrack
