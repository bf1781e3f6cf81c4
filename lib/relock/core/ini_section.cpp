#include "relock/core/ini_section.h"
#include "relock/core/ini_file.h"

#include <mrpt/config/CConfigFileMemory.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "relock/core/error.h"
#include "relock/core/files.h"

namespace relock::core {
namespace {

std::string format_double(double v) {
  std::ostringstream os;
  os.precision(12);
  os << v;
  return os.str();
}

long parse_long(const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE)
    throw std::invalid_argument("'" + text + "' is not an integer");
  return v;
}

// MRPT's reader keeps what follows a value; the run files of docs/FORMATS.md
// annotate values with trailing comments. A `#`, `;` or `//` after a blank
// starts one, so a path such as `a#b.ini` survives.
std::string strip_inline_comment(const std::string& value) {
  std::size_t cut = std::string::npos;
  for (std::size_t i = 1; i < value.size() && cut == std::string::npos; ++i) {
    const bool blank_before = value[i - 1] == ' ' || value[i - 1] == '\t';
    if (blank_before && (value[i] == '#' || value[i] == ';' || value.compare(i, 2, "//") == 0)) cut = i;
  }
  std::string v = value.substr(0, cut);
  if (!v.empty() && (v[0] == '#' || v[0] == ';')) v.clear();
  const auto e = v.find_last_not_of(" \t");
  return e == std::string::npos ? std::string() : v.substr(0, e + 1);
}

}  // namespace

void require_positive(const std::string& source, const std::string& section, const std::string& key, double value) {
  if (!(value > 0)) throw Error(source + ": [" + section + "] " + key + " must be > 0");
}

double parse_double(const std::string& text) {
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
    throw std::invalid_argument("'" + text + "' is not a finite number");
  return v;
}

bool parse_bool(const std::string& text) {
  std::string t = text;
  std::transform(t.begin(), t.end(), t.begin(), ::tolower);
  if (t == "true" || t == "1" || t == "yes" || t == "on") return true;
  if (t == "false" || t == "0" || t == "no" || t == "off") return false;
  throw std::invalid_argument("'" + text + "' is not true or false");
}

IniSection& IniSection::bind(const std::string& key, std::string doc,
                             std::function<void(const std::string&)> parse,
                             std::function<std::string()> format) {
  bindings_.push_back({key, std::move(doc), std::move(parse), std::move(format)});
  return *this;
}

IniSection& IniSection::add(const std::string& key, double& value, std::string doc) {
  return bind(
      key, std::move(doc), [&value](const std::string& s) { value = parse_double(s); },
      [&value] { return format_double(value); });
}

IniSection& IniSection::add(const std::string& key, int& value, std::string doc) {
  return bind(
      key, std::move(doc),
      [&value](const std::string& s) {
        const long v = parse_long(s);
        if (v < INT32_MIN || v > INT32_MAX) throw std::invalid_argument("'" + s + "' is out of range");
        value = static_cast<int>(v);
      },
      [&value] { return std::to_string(value); });
}

IniSection& IniSection::add(const std::string& key, unsigned& value, std::string doc) {
  return bind(
      key, std::move(doc),
      [&value](const std::string& s) {
        const long v = parse_long(s);
        if (v < 0 || v > static_cast<long>(UINT32_MAX))
          throw std::invalid_argument("'" + s + "' is not a non-negative integer");
        value = static_cast<unsigned>(v);
      },
      [&value] { return std::to_string(value); });
}

IniSection& IniSection::add(const std::string& key, bool& value, std::string doc) {
  return bind(
      key, std::move(doc), [&value](const std::string& s) { value = parse_bool(s); },
      [&value] { return std::string(value ? "true" : "false"); });
}

IniSection& IniSection::add(const std::string& key, std::string& value, std::string doc) {
  return bind(
      key, std::move(doc), [&value](const std::string& s) { value = s; }, [&value] { return value; });
}

IniSection& IniSection::add(const std::string& key, std::vector<std::string>& value,
                            std::string doc) {
  return bind(
      key, std::move(doc),
      [&value](const std::string& s) {
        std::istringstream is(s);
        value.clear();
        for (std::string w; is >> w;) value.push_back(w);
      },
      [&value] {
        std::string out;
        for (const auto& w : value) out += (out.empty() ? "" : " ") + w;
        return out;
      });
}

IniSection& IniSection::add_degrees(const std::string& key, double& radians, std::string doc) {
  if (key.size() < 4 || key.compare(key.size() - 4, 4, "_deg") != 0)
    throw Error("internal: degree key '" + key + "' must end in _deg");
  return bind(
      key, std::move(doc),
      [&radians](const std::string& s) { radians = parse_double(s) * M_PI / 180.0; },
      [&radians] { return format_double(radians * 180.0 / M_PI); });
}

std::vector<std::string> IniSection::keys() const {
  std::vector<std::string> out;
  for (const auto& b : bindings_) out.push_back(b.key);
  return out;
}

void IniSection::load(const mrpt::config::CConfigFileBase& cfg, const std::string& source) const {
  const std::string where = source + ": [" + name_ + "] ";
  std::vector<std::string> present;
  cfg.getAllKeys(name_, present);
  for (const auto& key : present) {
    const auto it = std::find_if(bindings_.begin(), bindings_.end(),
                                 [&](const Binding& b) { return b.key == key; });
    if (it == bindings_.end()) {
      std::string known;
      for (const auto& b : bindings_) known += (known.empty() ? "" : ", ") + b.key;
      throw Error(where + "unknown key '" + key + "' (known keys: " + known + ")");
    }
    const std::string text = strip_inline_comment(cfg.read_string(name_, key, "", false));
    try {
      it->parse(text);
    } catch (const std::invalid_argument& e) {
      throw Error(where + key + ": " + e.what());
    }
  }
}

void IniSection::save(std::ostream& out) const {
  out << '[' << name_ << "]\n";
  for (const auto& b : bindings_) {
    if (!b.doc.empty()) out << "# " << b.doc << '\n';
    out << b.key << " = " << b.format() << '\n';
  }
  out << '\n';
}

void require_known_sections(const mrpt::config::CConfigFileBase& cfg,
                            const std::vector<std::string>& known, const std::string& source) {
  std::vector<std::string> sections;
  cfg.getAllSections(sections);
  for (const auto& s : sections) {
    if (s.empty()) continue;
    if (std::find(known.begin(), known.end(), s) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw Error(source + ": unknown section [" + s + "] (known sections: " + list + ")");
    }
  }
}

namespace {

std::unique_ptr<mrpt::config::CConfigFileBase> parse_ini_text(const std::string& text, const std::string& source) {
  try {
    return std::make_unique<mrpt::config::CConfigFileMemory>(text);
  } catch (const std::exception& e) {
    // MRPT's parser throws its own exceptions (an unclosed `$env{`, say).
    throw Error(source + ": not a valid .ini file (" + concise_message(e) + ")");
  }
}

std::string read_text(const std::string& path) {
  require_readable_file(path);
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

std::unique_ptr<mrpt::config::CConfigFileBase> read_ini_file(const std::string& path) {
  return parse_ini_text(read_text(path), path);
}

void load_ini_file(const std::string& path, const std::vector<std::string>& overrides,
                   const std::vector<IniSection>& sections) {
  load_ini_text(read_text(path), path, overrides, sections);
}

void load_ini_text(const std::string& text, const std::string& source, const std::vector<std::string>& overrides,
                   const std::vector<IniSection>& sections) {
  const std::string& path = source;
  const auto file = parse_ini_text(text, source);
  auto& cfg = *file;
  for (const auto& ov : overrides) {
    const auto dot = ov.find('.'), eq = ov.find('=');
    if (dot == std::string::npos || eq == std::string::npos || dot == 0 || dot > eq)
      throw Error("--set '" + ov + "': expected Section.key=value");
    cfg.write(ov.substr(0, dot), ov.substr(dot + 1, eq - dot - 1), ov.substr(eq + 1));
  }
  std::vector<std::string> names;
  for (const auto& s : sections) names.push_back(s.name());
  require_known_sections(cfg, names, path);
  for (const auto& s : sections) s.load(cfg, path);
}

void save_ini_file(const std::string& path, const std::string& header, const std::vector<IniSection>& sections) {
  write_file_atomically(path, [&](std::ostream& out) {
    out << "# " << header << "\n\n";
    for (const auto& s : sections) s.save(out);
  });
}

}  // namespace relock::core
