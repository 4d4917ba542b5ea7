#pragma once
/// @file
/// Small CSV helpers for the experiment outputs: exact number formatting (shortest text that reads
/// back as the same double) and a reader for tests and post-processing.

#include <map>
#include <string>
#include <vector>

namespace proprio {

/// Appends the shortest decimal text that reads back as exactly `v` ("0.005", "27.5", "1e-07");
/// "nan" / "inf" / "-inf" for non-finite values.
void appendNumber(std::string* out, double v);
/// appendNumber() into a new string.
std::string formatNumber(double v);

/// A CSV file in memory: the header's column names and the rows' fields (as text).
struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;

  /// Index of a column. @throws std::out_of_range naming the column when there is none.
  int column(const std::string& name) const;
  /// Field of row r in the named column, as a double. @throws std::invalid_argument when the
  /// field is empty or not a number (naming row and column).
  double number(size_t r, const std::string& name) const;
  /// Field of row r in the named column, as text.
  const std::string& text(size_t r, const std::string& name) const;
};

/// Reads a CSV file with a header line; lines starting with '#' are skipped. Fields are split at
/// commas (no quoting). @throws std::runtime_error naming the file (and line) when it cannot be
/// read or a row's field count differs from the header's.
CsvTable readCsv(const std::string& path);

}  // namespace proprio
