// Numeric CSV tables with a header row: reading with errors that name file, line and column, and
// atomic writing at full double precision (shortest round-trip form).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace legtrack {

struct CsvReadOptions {
  // Field separator. ',' for the project's own files.
  char delimiter = ',';
  // Lines starting with this character (after leading spaces) are skipped. 0 disables.
  char comment = '#';
  // Accept "nan"/"NaN" and empty cells (read as NaN). Off: such a cell is an error naming it.
  bool allow_nan = false;
};

// A numeric table: `header` names the columns, `rows[i][j]` is row i, column j.
struct CsvTable {
  std::filesystem::path source;    // file it was read from (for messages)
  std::vector<std::string> header;
  // The comment lines before the header, in order, without the comment character, trimmed (e.g. a
  // writer's note of what the file is; WriteNumericCsv `comments`).
  std::vector<std::string> comments;
  std::vector<std::vector<double>> rows;
  std::vector<int> line_numbers;   // 1-based file line of each row (for messages)

  // Index of the column, or -1.
  int ColumnIndex(const std::string& name) const;
  // Index of the column; throws InputError naming the file, the missing column and those present.
  int RequireColumn(const std::string& name) const;
  // Copy of one column.
  std::vector<double> Column(const std::string& name) const;
  size_t NumRows() const { return rows.size(); }
};

// Reads a CSV file whose first non-comment line is the header and every other line holds numbers.
// Errors (InputError): unreadable file, empty file, duplicate column, a row with the wrong number of
// fields (line number), a cell that is not a number (line, column number and name, the text).
CsvTable ReadNumericCsv(const std::filesystem::path& path, const CsvReadOptions& options = {});
// The same for a file's text already read (e.g. to hash the bytes parsed); messages name `source`.
CsvTable ParseNumericCsv(std::string_view text, const std::filesystem::path& source,
                         const CsvReadOptions& options = {});

// Writes header + rows atomically, each number in its shortest exact (round-trip) form. `comments`
// (optional, one line each, no newline in them) go before the header as "# <text>" lines, which
// ReadNumericCsv keeps in CsvTable::comments (pandas: read_csv(..., comment='#')).
void WriteNumericCsv(const std::filesystem::path& path, const std::vector<std::string>& header,
                     const std::vector<std::vector<double>>& rows, const std::vector<std::string>& comments = {});

// Shortest decimal text that reads back to exactly `value` ("nan", "inf", "-inf" for non-finite).
std::string FormatDouble(double value);

// Parses a whole string as a double (leading/trailing spaces allowed). False if it is not a number.
bool ParseDouble(const std::string& text, double* value);

}  // namespace legtrack
