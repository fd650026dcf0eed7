#include "core/csv.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/text.h"

namespace legtrack {

int CsvTable::ColumnIndex(const std::string& name) const {
  for (size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int CsvTable::RequireColumn(const std::string& name) const {
  const int index = ColumnIndex(name);
  if (index < 0) {
    ThrowInputError(source.string(), "missing column '" + name + "' (columns present: " + Join(header) + ")",
                    "Add the column or choose the file that has it");
  }
  return index;
}

std::vector<double> CsvTable::Column(const std::string& name) const {
  const int j = RequireColumn(name);
  std::vector<double> out;
  out.reserve(rows.size());
  for (const auto& row : rows) out.push_back(row[j]);
  return out;
}

bool ParseDouble(const std::string& text, double* value) {
  const std::string t = Trim(text);
  if (t.empty()) return false;
  const char* begin = t.data();
  if (*begin == '+') ++begin;
  const char* end = t.data() + t.size();
  const auto result = std::from_chars(begin, end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

std::string FormatDouble(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

CsvTable ReadNumericCsv(const std::filesystem::path& path, const CsvReadOptions& options) {
  return ParseNumericCsv(ReadFileToString(path), path, options);  // InputError naming the path if unreadable
}

CsvTable ParseNumericCsv(std::string_view text, const std::filesystem::path& source, const CsvReadOptions& options) {
  CsvTable table;
  table.source = source;
  TextLines lines(text);
  bool have_header = false;
  std::string_view line;
  while (lines.Next(&line)) {
    const int line_number = lines.line_number();
    const std::string trimmed = Trim(line);
    if (trimmed.empty()) continue;
    if (options.comment != 0 && trimmed[0] == options.comment) {
      if (!have_header) table.comments.push_back(Trim(std::string_view(trimmed).substr(1)));
      continue;
    }
    const auto fields = SplitTrimmed(trimmed, options.delimiter);
    const std::string where = source.string() + " line " + std::to_string(line_number);
    if (!have_header) {
      std::set<std::string> seen;
      for (const auto& f : fields) {
        if (f.empty()) ThrowInputError(where, "empty column name in the header");
        if (!seen.insert(f).second) ThrowInputError(where, "column '" + f + "' appears twice in the header");
      }
      table.header = fields;
      have_header = true;
      continue;
    }
    if (fields.size() != table.header.size()) {
      ThrowInputError(where, "expected " + std::to_string(table.header.size()) + " fields as in the header, found " +
                                 std::to_string(fields.size()),
                      "Every row needs one value per column");
    }
    std::vector<double> row(fields.size());
    for (size_t j = 0; j < fields.size(); ++j) {
      double v = 0.0;
      const bool is_nan_text = fields[j].empty() || fields[j] == "nan" || fields[j] == "NaN" || fields[j] == "NAN";
      if (is_nan_text && options.allow_nan) {
        v = std::numeric_limits<double>::quiet_NaN();
      } else if (!ParseDouble(fields[j], &v) || (std::isnan(v) && !options.allow_nan)) {
        ThrowInputError(where + ", column " + std::to_string(j + 1) + " ('" + table.header[j] + "')",
                        "'" + fields[j] + "' is not a number",
                        options.allow_nan ? "" : "Missing values (empty or NaN) are not allowed in this file");
      }
      row[j] = v;
    }
    table.rows.push_back(std::move(row));
    table.line_numbers.push_back(line_number);
  }
  if (!have_header) ThrowInputError(source.string(), "the CSV file is empty (no header row)");
  return table;
}

void WriteNumericCsv(const std::filesystem::path& path, const std::vector<std::string>& header,
                     const std::vector<std::vector<double>>& rows, const std::vector<std::string>& comments) {
  std::string out;
  for (const std::string& comment : comments) {
    LEGTRACK_CHECK(comment.find('\n') == std::string::npos) << "a CSV comment spans lines: " << comment;
    out += "# " + comment + '\n';
  }
  for (size_t j = 0; j < header.size(); ++j) out += (j ? "," : "") + header[j];
  out += '\n';
  for (const auto& row : rows) {
    LEGTRACK_CHECK(row.size() == header.size()) << "row of " << row.size() << " for " << header.size() << " columns";
    for (size_t j = 0; j < row.size(); ++j) {
      if (j) out += ',';
      out += FormatDouble(row[j]);
    }
    out += '\n';
  }
  WriteFileAtomically(path, out);
}

}  // namespace legtrack
