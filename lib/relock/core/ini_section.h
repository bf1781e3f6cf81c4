#pragma once

#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

namespace mrpt::config {
class CConfigFileBase;
}

namespace relock::core {

/// Binds the keys of one `.ini` section to the fields of a plain options
/// struct. One list of bindings serves loading and saving, so the two stay
/// symmetric (as mp2p_icp's options do), and a key in the file that nothing
/// is bound to is an error naming it: a typo must never fall back silently
/// to a default. Keys absent from the file keep the field's default.
class IniSection {
 public:
  explicit IniSection(std::string name) : name_(std::move(name)) {}

  IniSection& add(const std::string& key, double& value, std::string doc = {});
  IniSection& add(const std::string& key, int& value, std::string doc = {});
  IniSection& add(const std::string& key, unsigned& value, std::string doc = {});
  IniSection& add(const std::string& key, bool& value, std::string doc = {});
  IniSection& add(const std::string& key, std::string& value, std::string doc = {});
  /// A blank-separated list of words.
  IniSection& add(const std::string& key, std::vector<std::string>& value, std::string doc = {});
  /// The file holds degrees (the key must end in `_deg`), the field radians.
  IniSection& add_degrees(const std::string& key, double& radians, std::string doc = {});

  const std::string& name() const { return name_; }
  std::vector<std::string> keys() const;

  /// Reads every bound key present in `cfg`; throws relock::Error
  /// "source: [section] key: why" on an unknown key or a malformed value.
  void load(const mrpt::config::CConfigFileBase& cfg, const std::string& source) const;
  /// Writes the section as `.ini` text: every bound key with its current
  /// value, each preceded by its doc as a `#` comment.
  void save(std::ostream& out) const;

 private:
  struct Binding {
    std::string key;
    std::string doc;
    std::function<void(const std::string& text)> parse;  // throws std::invalid_argument
    std::function<std::string()> format;
  };
  IniSection& bind(const std::string& key, std::string doc, std::function<void(const std::string&)> parse,
                   std::function<std::string()> format);

  std::string name_;
  std::vector<Binding> bindings_;
};

/// Throws relock::Error "source: [section] key must be > 0" unless value > 0
/// (NaN fails): the one check of options validated in one place.
void require_positive(const std::string& source, const std::string& section, const std::string& key, double value);

/// Parses a whole string as a finite number; throws std::invalid_argument.
double parse_double(const std::string& text);
/// Parses "true/false/1/0/yes/no/on/off"; throws std::invalid_argument.
bool parse_bool(const std::string& text);

/// Throws relock::Error for a section of `cfg` not in `known`: a misspelt
/// section would otherwise be ignored whole.
void require_known_sections(const mrpt::config::CConfigFileBase& cfg,
                            const std::vector<std::string>& known, const std::string& source);

/// Loads `sections` from the `.ini` file at `path`, with `overrides`
/// ("Section.key=value", as `--set` gives them) applied on top. A section
/// of the file that is not in `sections` is an error.
void load_ini_file(const std::string& path, const std::vector<std::string>& overrides,
                   const std::vector<IniSection>& sections);
/// The same for `.ini` text; errors name `source`.
void load_ini_text(const std::string& text, const std::string& source, const std::vector<std::string>& overrides,
                   const std::vector<IniSection>& sections);
/// Writes `sections` as an `.ini` file (complete or not at all), `header`
/// as a leading comment.
void save_ini_file(const std::string& path, const std::string& header, const std::vector<IniSection>& sections);

}  // namespace relock::core
