#include "core/opensim_storage.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/log.h"
#include "core/text.h"

namespace legtrack {

std::string OpenSimCoordinateName(const std::string& label) {
  if (label.empty() || label.front() != '/') return label;
  // /jointset/<joint>/<coordinate>/value
  const auto last = label.rfind('/');
  if (last == std::string::npos || label.substr(last + 1) != "value") return "";
  const auto previous = label.rfind('/', last - 1);
  if (previous == std::string::npos) return "";
  return label.substr(previous + 1, last - previous - 1);
}

int OpenSimStorage::ColumnIndex(const std::string& wanted) const {
  for (size_t i = 0; i < column_labels.size(); ++i) {
    if (column_labels[i] == wanted) return static_cast<int>(i);
  }
  for (size_t i = 0; i < column_labels.size(); ++i) {
    if (OpenSimCoordinateName(column_labels[i]) == wanted) return static_cast<int>(i);
  }
  return -1;
}

std::string OpenSimStorage::HeaderValue(const std::string& key) const {
  for (const auto& [k, v] : header_entries) {
    if (k == key) return v;
  }
  return "";
}

bool OpenSimStorage::WrittenByLegtrack() const {
  for (const std::string& line : header_text) {
    if (line.starts_with(kLegtrackMotionMarker)) return true;
  }
  return false;
}

OpenSimStorage ReadOpenSimStorage(const std::filesystem::path& path) {
  return ParseOpenSimStorage(ReadFileToString(path), path);  // InputError naming the path if unreadable
}

OpenSimStorage ParseOpenSimStorage(std::string_view text, const std::filesystem::path& source) {
  TextLines in(text);
  OpenSimStorage storage;
  storage.source = source;
  const std::string file = source.string();
  std::string_view line;
  bool end_header = false;
  while (in.Next(&line)) {
    const std::string t = Trim(line);
    if (t == "endheader") {
      end_header = true;
      break;
    }
    if (in.line_number() == 1 && t.find('=') == std::string::npos) {
      storage.name = t;
      continue;
    }
    if (t.empty()) continue;
    const auto eq = t.find('=');
    if (eq == std::string::npos) {  // free text (old headers, legtrack's description)
      storage.header_text.push_back(t);
      continue;
    }
    const std::string key = Trim(t.substr(0, eq));
    const std::string value = Trim(t.substr(eq + 1));
    if (key.empty() || key.find(' ') != std::string::npos) {
      storage.header_text.push_back(t);
      continue;
    }
    storage.header_entries.emplace_back(key, value);
    if (key == "inDegrees") {
      const std::string v = Lower(value);
      if (v != "yes" && v != "no") {
        ThrowInputError(file + ":" + std::to_string(in.line_number()),
                        "inDegrees is '" + value + "', expected yes or no",
                        "Fix the header line; OpenSim writes inDegrees=yes or inDegrees=no");
      }
      storage.in_degrees = v == "yes";
      storage.has_in_degrees_key = true;
    }
  }
  if (!end_header) {
    ThrowInputError(file, "no 'endheader' line found",
                    "Is this an OpenSim .mot/.sto file? The header must end with a line 'endheader'");
  }
  // Label row: the first non-empty line after endheader.
  while (in.Next(&line)) {
    if (!TrimView(line).empty()) break;
  }
  storage.column_labels = SplitTabsOrWhitespace(line);
  if (storage.column_labels.empty()) {
    ThrowInputError(file + ":" + std::to_string(in.line_number()), "no column labels after 'endheader'",
                    "The line after 'endheader' must name the columns (time first)");
  }
  std::set<std::string> seen;
  for (const auto& label : storage.column_labels) {
    if (!seen.insert(label).second) {
      ThrowInputError(file + ":" + std::to_string(in.line_number()), "duplicate column label '" + label + "'",
                      "Each column must have a unique label");
    }
  }
  const size_t num_columns = storage.column_labels.size();
  while (in.Next(&line)) {
    if (TrimView(line).empty()) continue;
    const std::vector<std::string> fields = SplitTabsOrWhitespace(line);
    if (fields.size() != num_columns) {
      ThrowInputError(file + " line " + std::to_string(in.line_number()),
                      "has " + CountOf(fields.size(), "value") + " but the label row names " +
                          CountOf(num_columns, "column"),
                      "Check for a truncated or ragged row");
    }
    std::vector<double> row(num_columns);
    for (size_t j = 0; j < num_columns; ++j) {
      if (!ParseDouble(fields[j], &row[j]) || std::isnan(row[j])) {
        ThrowInputError(file + " line " + std::to_string(in.line_number()) + ", column " + std::to_string(j + 1) +
                            " ('" + storage.column_labels[j] + "')",
                        "'" + fields[j] + "' is not a number", "Every value after the label row must be a number");
      }
    }
    storage.rows.push_back(std::move(row));
    storage.line_numbers.push_back(in.line_number());
  }
  auto check_count = [&](const char* key, size_t actual) {
    const std::string text = storage.HeaderValue(key);
    if (text.empty()) return;
    double declared = 0.0;
    if (!ParseDouble(text, &declared) || declared != static_cast<double>(actual)) {
      ThrowInputError(file, std::string("header says ") + key + "=" + text + " but the table has " +
                                std::to_string(actual),
                      "The file may be truncated; re-export it");
    }
  };
  check_count("nRows", storage.rows.size());
  // nColumns is advisory: OpenSim exports exist whose header counts columns that were dropped later
  // (the Rajagopal example's coordinates.sto says nColumns=40 and has 32), so a mismatch only warns.
  const std::string declared_columns = storage.HeaderValue("nColumns");
  if (!declared_columns.empty() && declared_columns != std::to_string(num_columns)) {
    LogWarning(file + ": header says nColumns=" + declared_columns + " but the label row has " +
               CountOf(num_columns, "column") + "; using the label row");
  }
  return storage;
}

void WriteOpenSimMotion(const std::filesystem::path& path, const std::string& name,
                        const std::vector<std::string>& column_labels,
                        const std::vector<std::vector<double>>& rows, bool in_degrees,
                        const std::string& description) {
  std::ostringstream out;
  out << name << "\nversion=1\nnRows=" << rows.size() << "\nnColumns=" << column_labels.size()
      << "\ninDegrees=" << (in_degrees ? "yes" : "no") << "\n";
  if (!description.empty()) {
    out << "\n" << description;
    if (description.back() != '\n') out << "\n";
  }
  out << "endheader\n";
  for (size_t j = 0; j < column_labels.size(); ++j) out << (j ? "\t" : "") << column_labels[j];
  out << "\n";
  for (const auto& row : rows) {
    LEGTRACK_CHECK(row.size() == column_labels.size())
        << "row of " << row.size() << " values for " << column_labels.size() << " labels";
    for (size_t j = 0; j < row.size(); ++j) out << (j ? "\t" : "") << FormatDouble(row[j]);
    out << "\n";
  }
  WriteFileAtomically(path, out.str());
}

}  // namespace legtrack
