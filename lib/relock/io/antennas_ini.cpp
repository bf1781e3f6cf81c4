#include "relock/io/antennas_ini.h"

#include <mrpt/config/CConfigFileBase.h>

#include <algorithm>

#include "relock/core/error.h"
#include "relock/core/ini_section.h"
#include "relock/core/ini_file.h"
#include "relock/io/csv.h"

namespace relock::io {
namespace {

core::IniSection bind_antenna(const std::string& section, core::AntennaMount& a) {
  core::IniSection s(section);
  s.add("x", a.x, "m, robot frame")
      .add("y", a.y, "m, robot frame")
      .add("z", a.z, "m above the floor")
      .add_degrees("yaw_deg", a.yaw, "boresight heading relative to the robot's x axis")
      .add_degrees("beam_width_deg", a.beam_width, "full half-power beam width");
  return s;
}

void validate(const core::AntennaMount& a, const std::string& where) {
  if (!(a.beam_width > 0.0 && a.beam_width <= 2.0 * M_PI))
    throw Error(where + "beam_width_deg must be in (0, 360]");
}

}  // namespace

core::AntennaMounts read_antennas_ini(const std::string& path) {
  const auto file = core::read_ini_file(path);
  const auto& cfg = *file;
  std::vector<std::string> sections;
  cfg.getAllSections(sections);
  core::AntennaMounts out;
  for (const auto& sec : sections) {
    if (sec.empty()) continue;
    const std::string prefix = "antenna_";
    int port = 0;
    try {
      if (sec.rfind(prefix, 0) != 0) throw std::invalid_argument("");
      size_t used = 0;
      port = std::stoi(sec.substr(prefix.size()), &used);
      if (used != sec.size() - prefix.size()) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw Error(path + ": section [" + sec + "] is not of the form [antenna_<port>]");
    }
    core::AntennaMount a;
    a.port = port;
    bind_antenna(sec, a).load(cfg, path);
    validate(a, path + ": [" + sec + "] ");
    out.push_back(a);
  }
  if (out.empty()) throw Error(path + ": no [antenna_<port>] section");
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.port < b.port; });
  // [antenna_1] and [antenna_01] are one port: which mount would a read take?
  for (std::size_t i = 1; i < out.size(); ++i)
    if (out[i].port == out[i - 1].port)
      throw Error(path + ": port " + std::to_string(out[i].port) + " is described by two sections");
  return out;
}

void write_antennas_ini(const std::string& path, const core::AntennaMounts& antennas) {
  write_file_atomically(path, [&](std::ostream& out) {
    for (auto a : antennas) bind_antenna("antenna_" + std::to_string(a.port), a).save(out);
  });
}

}  // namespace relock::io
