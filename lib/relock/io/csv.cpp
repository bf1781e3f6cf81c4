#include "relock/io/csv.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "relock/core/error.h"
#include "relock/core/interrupt.h"

namespace relock::io {
namespace {

template <typename T>
std::string shortest(T v) {
  char text[64];
  const auto end = std::to_chars(text, text + sizeof text, v).ptr;  // shortest round trip (C++17)
  return std::string(text, end);
}

}  // namespace

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

std::string exact_decimal(double v) { return shortest(v); }
std::string exact_decimal(float v) { return shortest(v); }

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const auto comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

CsvReader::CsvReader(std::string path) : path_(std::move(path)) {
  require_readable_file(path_);
  in_.open(path_);
  std::string line;
  while (std::getline(in_, line)) {
    ++line_;
    if (line_ == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    header_ = split_csv_line(t);
    return;
  }
  throw Error(path_ + ": empty file, expected a header line");
}

std::optional<std::size_t> CsvReader::optional_column(const std::string& name) const {
  const auto it = std::find(header_.begin(), header_.end(), name);
  if (it == header_.end()) return std::nullopt;
  return static_cast<std::size_t>(it - header_.begin());
}

std::size_t CsvReader::column(const std::string& name) const {
  if (const auto c = optional_column(name)) return *c;
  std::string have;
  for (const auto& h : header_) have += (have.empty() ? "" : ",") + h;
  throw Error(path_ + ": missing column '" + name + "' (header is '" + have + "')");
}

bool CsvReader::next_row() {
  throw_if_interrupted();
  std::string line;
  while (std::getline(in_, line)) {
    ++line_;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    fields_ = split_csv_line(t);
    if (fields_.size() < header_.size())
      fail("expected " + std::to_string(header_.size()) + " fields, found " +
           std::to_string(fields_.size()));
    return true;
  }
  if (in_.bad()) fail("read error");
  return false;
}

double CsvReader::number(std::size_t col) const {
  const auto v = optional_number(col);
  if (!v) fail("column '" + header_.at(col) + "' is empty");
  return *v;
}

std::optional<double> CsvReader::optional_number(std::size_t col) const {
  const std::string& s = fields_.at(col);
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE)
    fail("column '" + header_.at(col) + "': '" + s + "' is not a number");
  if (!std::isfinite(v)) fail("column '" + header_.at(col) + "': '" + s + "' is not finite");
  return v;
}

long CsvReader::integer(std::size_t col) const {
  const std::string& s = fields_.at(col);
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s.c_str(), &end, 10);
  if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE)
    fail("column '" + header_.at(col) + "': '" + s + "' is not an integer");
  return v;
}

void CsvReader::fail(const std::string& message) const {
  throw Error(path_ + ":" + std::to_string(line_) + ": " + message);
}

}  // namespace relock::io
