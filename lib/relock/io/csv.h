#pragma once

#include <cstddef>
#include <fstream>
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "relock/core/files.h"

namespace relock::io {

/// Reads a comma-separated file with a header line, field by field, so that
/// every format reader reports bad input the same way: `file:line: what`.
/// Blank lines and lines starting with '#' are skipped; a UTF-8 BOM and
/// Windows line ends are accepted.
class CsvReader {
 public:
  /// Opens the file and reads its header; throws relock::Error when the file
  /// cannot be opened or has no header.
  explicit CsvReader(std::string path);

  /// The index of a required column; throws naming the missing column.
  std::size_t column(const std::string& name) const;
  std::optional<std::size_t> optional_column(const std::string& name) const;
  bool has_column(const std::string& name) const { return optional_column(name).has_value(); }

  /// Advances to the next data row; false at the end of the file. Throws if
  /// the row has fewer fields than the header.
  bool next_row();

  const std::string& path() const { return path_; }
  int line() const { return line_; }
  const std::string& field(std::size_t col) const { return fields_.at(col); }
  bool empty(std::size_t col) const { return fields_.at(col).empty(); }
  /// A finite number; an empty, non-numeric or NaN field is an error.
  double number(std::size_t col) const;
  /// Like number(), but an empty field gives nullopt.
  std::optional<double> optional_number(std::size_t col) const;
  long integer(std::size_t col) const;

  /// Throws relock::Error "path:line: message".
  [[noreturn]] void fail(const std::string& message) const;

 private:
  std::string path_;
  std::ifstream in_;
  int line_ = 0;
  std::vector<std::string> header_;
  std::vector<std::string> fields_;
};

/// The shortest decimal text that reads back (strtod, strtof) as exactly
/// `v`: what `relock export` writes, so that export then import rebuilds the
/// recording bit for bit (a fixed number of decimals would round the
/// readings, and every tracker downstream would follow the rounding).
std::string exact_decimal(double v);
std::string exact_decimal(float v);

/// The text without the blanks and line ends around it.
std::string trim(const std::string& s);

/// Splits a line at commas and trims blanks around each field.
std::vector<std::string> split_csv_line(const std::string& line);

}  // namespace relock::io
