#include "tracking/recording.h"

#include <mrpt/maps/COccupancyGridMap2D.h>

#include <algorithm>
#include <filesystem>
#include <map>

#include "relock/io/antennas_ini.h"
#include "relock/io/map_loader.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"

namespace relock::test {

Recording load_recording(const std::string& base, const std::string& map) {
  Recording r;
  io::RawlogReader reader(base + ".rawlog");
  io::RawlogEvent e;
  while (reader.next(e)) r.events.push_back(e);
  r.truth = io::read_tum(base + ".gt.tum");
  r.tags = io::read_tags_csv(base + ".tags.csv");
  r.mounts = io::read_antennas_ini(base + ".antennas.ini");
  if (!map.empty()) r.grid = io::load_occupancy_grid(map).grid;
  return r;
}

void drop_rfid_between(Recording& r, double t0, double t1) {
  r.events.erase(std::remove_if(r.events.begin(), r.events.end(),
                                [&](const io::RawlogEvent& e) {
                                  return std::holds_alternative<io::RfidEvent>(e) && io::event_time(e) > t0 &&
                                         io::event_time(e) < t1;
                                }),
                 r.events.end());
}

const Recording& bundled_recording(const std::string& name) {
  static std::map<std::string, Recording> cache;
  auto it = cache.find(name);
  if (it != cache.end()) return it->second;
  const std::string src = RELOCK_SOURCE_DIR;
  const std::string map = src + "/maps/" + name + ".gridmap.gz";
  return cache.emplace(name, load_recording(src + "/rawlogs/" + name, std::filesystem::exists(map) ? map : "")).first->second;
}

}  // namespace relock::test
