// Reading the shared AdaRF archives (../shared/data/adarf, see its
// SOURCE.md) for the benches: ground truth, the raw reads of one experiment,
// and their conversion to relock's input files (reads.csv, trajectory.tum,
// tags.csv, antennas.ini). The data is never copied into the repository:
// archives are extracted to, and files written under, a temporary folder.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "relock/core/antenna.h"
#include "relock/core/error.h"
#include "relock/core/rfid_read.h"
#include "relock/core/tag.h"
#include "relock/core/trajectory.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/reads_csv.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"

namespace relock::bench::adarf {

namespace fs = std::filesystem;

struct Truth {
  std::string epc;
  Eigen::Vector3d p;
};

/// ground_truth_tags.csv: per "<dataset>/<split>/<experiment>" the tags with a position.
inline std::map<std::string, std::vector<Truth>> read_truth(const std::string& path) {
  std::map<std::string, std::vector<Truth>> out;
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open");
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (f.size() < 14 || (f[13] != "ok" && f[13] != "extended_end_tag" && f[13] != "ok_3_rows_z_offset")) continue;
    out[f[0] + "/" + f[1] + "/" + f[2]].push_back({f[3], {std::stod(f[6]), std::stod(f[7]), std::stod(f[8])}});
  }
  return out;
}

/// One experiment archive of a split folder such as raw/D2_test.
struct Experiment {
  std::string split;    // "D2_test"
  std::string name;     // "190110-01-50-8"
  fs::path archive;
  std::string key() const { return split.substr(1, 1) + "/" + split.substr(3) + "/" + name; }
};

inline std::vector<Experiment> list_experiments(const fs::path& root, const std::vector<std::string>& splits) {
  std::vector<Experiment> out;
  for (const auto& split : splits) {
    const fs::path dir = root / "raw" / split;
    if (!fs::exists(dir)) continue;
    std::vector<Experiment> here;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string file = e.path().filename().string();
      if (file.size() > 7 && file.substr(file.size() - 7) == ".tar.xz")
        here.push_back({split, file.substr(0, file.size() - 7), e.path()});
    }
    std::sort(here.begin(), here.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
    out.insert(out.end(), here.begin(), here.end());
  }
  return out;
}

/// One raw CSV row: stop = the k of <k>.csv, the file's rows in their order.
struct RawRead {
  int stop = 0;
  std::string epc;
  long long freq = 0;
  double rssi = 0, phase = 0, x = 0;
};

/// A temporary folder for extracting archives, private to this process:
/// several benches running at once must not empty each other's.
inline fs::path extract_folder(const std::string& name) {
  return fs::temp_directory_path() / (name + "." + std::to_string(::getpid()));
}

/// Extracts the archive into `tmp` (emptied first) and reads every row of
/// the EPCs in `epcs` (all when empty).
inline std::vector<RawRead> read_raw(const Experiment& ex, const fs::path& tmp, const std::set<std::string>& epcs) {
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  if (std::system(("tar xJf '" + ex.archive.string() + "' -C '" + tmp.string() + "'").c_str()) != 0)
    throw Error(ex.archive.string() + ": cannot extract");
  std::vector<RawRead> out;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(tmp / ex.name))
    if (e.path().extension() == ".csv") files.push_back(e.path());
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return std::stoi(a.stem().string()) < std::stoi(b.stem().string());
  });
  for (const auto& file : files) {
    const int stop = std::stoi(file.stem().string());
    std::ifstream in(file);
    std::string line;
    std::getline(in, line);  // header (with a BOM)
    while (std::getline(in, line)) {
      // epc,antennaIndex,frequency,time,RSSI,phase,dopplerShift,velocity,x,y,z,angle
      std::size_t pos[12], n = 0, start = 0;
      for (std::size_t i = 0; i <= line.size() && n < 12; ++i)
        if (i == line.size() || line[i] == ',') pos[n++] = start, start = i + 1;
      if (n < 9) continue;
      RawRead r;
      r.epc = line.substr(pos[0], pos[1] - pos[0] - 1);
      if (!epcs.empty() && !epcs.count(r.epc)) continue;
      r.stop = stop;
      r.freq = std::atoll(line.c_str() + pos[2]);
      r.rssi = std::atof(line.c_str() + pos[4]);
      // The reader reports [0, 2*pi] with both ends, rounded to 15 digits
      // (6.28318530717959 > 2*pi); relock takes [0, 2*pi), where 2*pi is 0.
      r.phase = std::fmod(std::atof(line.c_str() + pos[5]), 2.0 * M_PI);
      if (r.phase < 0.0) r.phase += 2.0 * M_PI;
      r.x = std::atof(line.c_str() + pos[8]);
      out.push_back(std::move(r));
    }
  }
  fs::remove_all(tmp);
  return out;
}

/// The stops in the order of the antenna position along the slide (some
/// experiments are permuted or swept twice): that order stands for time,
/// as the archives have no timestamps. Returns stop -> (rank, x).
inline std::map<int, std::pair<int, double>> stop_order(const std::vector<RawRead>& raw) {
  std::map<int, std::pair<double, int>> sum;  // stop -> (sum x, n)
  for (const auto& r : raw) sum[r.stop].first += r.x, sum[r.stop].second++;
  std::vector<std::pair<double, int>> order;
  for (const auto& [stop, s] : sum) order.emplace_back(s.first / s.second, stop);
  std::sort(order.begin(), order.end());
  std::map<int, std::pair<int, double>> out;
  for (std::size_t i = 0; i < order.size(); ++i) out[order[i].second] = {static_cast<int>(i), order[i].first};
  return out;
}

/// relock's inputs for one experiment, every raw read kept. The antenna is
/// the robot: it stands at stop i (rank along the slide) from t = i period
/// to i period + dwell, its reads spread evenly over that time in file
/// order, and moves to the next stop in the rest of the period. It faces +y
/// (the tag rows) from the robot origin at z = 0, the tags' height. The
/// archives have no time: the period is short (0.1 s, a slide at 0.2 m/s)
/// so that the reader's channel hopping, which reads one channel in a part
/// of each stop only, leaves no link without reads for 0.5 s (the default
/// segmentation gap) between two stops 2 cm apart.
struct Converted {
  std::vector<core::RfidRead> reads;
  core::Trajectory trajectory;
  core::TagMap tags;
  core::AntennaMounts antennas;
};

inline Converted convert(const std::vector<RawRead>& raw, const std::vector<Truth>& truth, double period = 0.1,
                         double dwell = 0.08) {
  Converted c;
  const auto order = stop_order(raw);
  std::map<int, std::size_t> per_stop, seen;
  for (const auto& r : raw) per_stop[r.stop]++;
  std::vector<std::pair<double, const RawRead*>> timed;
  for (const auto& r : raw) {
    const int rank = order.at(r.stop).first;
    timed.emplace_back(rank * period + dwell * static_cast<double>(seen[r.stop]++) / static_cast<double>(per_stop[r.stop]),
                       &r);
  }
  std::stable_sort(timed.begin(), timed.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [t, r] : timed) c.reads.push_back({t, r->epc, 1, r->phase, r->rssi, static_cast<double>(r->freq)});
  std::vector<std::pair<int, double>> stops;
  for (const auto& [stop, rx] : order) stops.push_back(rx);
  std::sort(stops.begin(), stops.end());
  for (const auto& [rank, x] : stops) {
    c.trajectory.push_back({rank * period, {x, 0.0, 0.0}});
    c.trajectory.push_back({rank * period + dwell, {x, 0.0, 0.0}});
  }
  for (const auto& t : truth) c.tags.add({t.epc, t.p.x(), t.p.y(), t.p.z(), core::TagRole::kTarget});
  c.antennas = {core::AntennaMount{1, 0.0, 0.0, 0.0, M_PI / 2, 100 * M_PI / 180}};
  return c;
}

/// Writes reads.csv, trajectory.tum, tags.csv and antennas.ini into `dir`.
inline void write(const Converted& c, const fs::path& dir) {
  fs::create_directories(dir);
  io::write_reads_csv((dir / "reads.csv").string(), c.reads);
  io::write_tum((dir / "trajectory.tum").string(), c.trajectory);
  io::write_tags_csv((dir / "tags.csv").string(), c.tags);
  io::write_antennas_ini((dir / "antennas.ini").string(), c.antennas);
}

}  // namespace relock::bench::adarf
