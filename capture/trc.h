// TRC marker files (OpenSim's text format) into and out of MarkerRecording.
//
// The layout read (every variant in ../shared/data/mocap):
//   line 1  PathFileType <n> (X/Y/Z) <name>          (must start with "PathFileType")
//   line 2  DataRate CameraRate NumFrames NumMarkers Units OrigDataRate OrigDataStartFrame OrigNumFrames
//   line 3  the values of line 2, in the same order   (tabs, runs of tabs or spaces; extra keys ignored)
//   line 4  Frame# Time <name 1> <name 2> ...          (names are the non-empty cells after Time, in order)
//   line 5  X1 Y1 Z1 X2 Y2 Z2 ...                      (only counted: 3 per marker)
//   then    rows of Frame#, Time and X Y Z per marker; blank or whitespace-only lines are skipped.
// Required keys: DataRate (Hz, > 0), NumFrames, NumMarkers and Units (mm, cm or m; see StringToLengthUnit).
// Cells: a line with a tab is split at every tab (so an empty cell is a gap); a line without tabs at runs of
// spaces. "nan"/"NaN" and empty cells are gaps; if any coordinate of a marker is missing, the whole
// sample is missing. Trailing empty cells beyond the last marker are ignored. A row that stops early at a
// marker boundary (the last markers left out) has those markers missing; see allow_short_rows.
//
// Errors (InputError naming the file and the 1-based line): not a TRC header, a missing key, unknown units,
// NumMarkers that disagrees with the names on line 4 or the X/Y/Z labels on line 5, duplicate marker
// names, a row with more cells than 2 + 3 x markers or that stops inside a marker's triple ("ragged"), a
// cell that is not a number or is infinite ("inf": a TRC's gap is empty or NaN; line, column and
// marker) or beyond 1e4 m from the origin once the unit is applied, a time that does not increase from the
// row before (repeated or running backwards: both lines and times), and (by default) a row count that
// disagrees with NumFrames.
#pragma once

#include <filesystem>
#include <string_view>

#include "capture/marker_recording.h"

namespace legtrack {

struct TrcReadOptions {
  // The file's vertical axis. kAuto: Y, OpenSim's convention (the TRC header has no up-axis field). Use kZ
  // for TRC files written straight from a Z-up lab frame, e.g. OpenSim's std_walking2_markers.trc, which
  // OpenSim's C3D reader wrote without rotating.
  UpAxis up_axis = UpAxis::kAuto;
  // A row with fewer cells than 2 + 3 x NumMarkers that ends at a marker boundary: true reads the markers
  // left out as missing (some exporters drop trailing empty markers); false makes it an error.
  bool allow_short_rows = true;
  // The number of data rows must equal the header's NumFrames (a shorter file is usually a truncated
  // copy). Turn off for hand-edited files whose header was not updated.
  bool require_header_frame_count = true;
};

// Reads a TRC file. Positions become metres in the world frame (z up) as marker_recording.h describes.
// Times and frame numbers are taken from the Time and Frame# columns.
MarkerRecording ReadTrc(const std::filesystem::path& path, const TrcReadOptions& options = {});

// The same from a file's text already read (ReadTrc reads the file once and calls this), e.g. to hash
// the very bytes parsed; `source` names the data in messages (file and line) and becomes
// recording.source().
MarkerRecording ParseTrc(std::string_view text, const std::filesystem::path& source,
                         const TrcReadOptions& options = {});

struct TrcWriteOptions {
  // Units written in the header and used for the numbers. Metres (the default) round-trip exactly through
  // ReadTrc; mm (what most OpenSim examples use) round-trips to within a few ulp (x 1000 / 1000).
  LengthUnit units = LengthUnit::kMetre;
  // Vertical axis of the written file. kAuto and kY write OpenSim's Y-up ground (the inverse of the
  // reader's rotation), so ReadTrc with up_axis kAuto reads the same world positions back. kZ writes the
  // world frame unrotated.
  UpAxis up_axis = UpAxis::kAuto;
  // Digits after the decimal point; -1 (the default) writes the shortest text that reads back to exactly
  // the same double. 0..17 gives fixed notation (OpenSim writes 5-6 digits), and the round trip is then
  // exact only to that precision.
  int decimals = -1;
};

// Writes the standard 5-line OpenSim header (DataRate CameraRate NumFrames NumMarkers Units OrigDataRate
// OrigDataStartFrame OrigNumFrames; CameraRate and OrigDataRate = the frame rate), a blank line, and one
// tab-separated row per frame (Frame#, Time, X Y Z per marker; missing samples written as NaN, which OpenSim
// reads as missing). Written atomically; on an InputError (frame rate not positive and finite, a non-finite
// time, a marker name with a tab or newline, decimals out of range) nothing is written.
void WriteTrc(const std::filesystem::path& path, const MarkerRecording& recording,
              const TrcWriteOptions& options = {});

}  // namespace legtrack
