#include "relock/pipeline/run.h"
#include "relock/pipeline/recording_health.h"
#include "relock/core/concurrency.h"
#include "relock/pipeline/tracker_feed.h"

#include <mrpt/maps/COccupancyGridMap2D.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <future>
#include <iomanip>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "relock/core/error.h"
#include "relock/core/files.h"
#include "relock/core/interrupt.h"
#include "relock/core/read_log.h"
#include "relock/correction/drift_correction.h"
#include "relock/eval/statistics.h"
#include "relock/eval/track_agreement.h"
#include "relock/eval/trajectory_metrics.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/map_loader.h"
#include "relock/io/rawlog_info.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"
#include "relock/report/line_plot.h"
#include "relock/report/map_canvas.h"
#include "relock/report/tag_figures.h"
#include "relock/rfid/tag_localization.h"
#include "relock/tracking/isar_tracker.h"
#include "relock/tracking/odometry_tracker.h"
#include "relock/tracking/particle_filter_tracker.h"
#include "relock/tracking/rfid_tracker.h"

namespace relock::pipeline {
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

namespace {

const char* const kTrackerOrder[] = {"odometry", "lidar", "rfid", "isar", "fused"};

using Clock = std::chrono::steady_clock;

// The process's peak resident memory so far, MB (getrusage: kB on Linux).
double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// A number, or null when it could not be computed: never a made-up value.
Json number(std::optional<double> v) { return v && std::isfinite(*v) ? Json(*v) : Json(nullptr); }

bool enabled(const RunOptions& o, const std::string& t) {
  return std::find(o.trackers.enabled.begin(), o.trackers.enabled.end(), t) != o.trackers.enabled.end();
}

// What the run reads besides the recording.
struct Inputs {
  std::optional<core::Trajectory> truth;
  std::shared_ptr<mrpt::maps::COccupancyGridMap2D> grid;
  std::optional<core::TagMap> tags;
  core::AntennaMounts mounts;  // from [input] antennas; else the recording's
  std::optional<core::Pose2D> start;  // the configured initial pose; nullopt: global
};

Inputs read_inputs(const RunOptions& o, const std::function<void(const std::string&)>& warn) {
  Inputs in;
  // Ground truth: as configured, else beside the rawlog.
  std::string gt = o.input.ground_truth;
  if (gt.empty() && fs::exists(io::ground_truth_path_for(o.input.rawlog))) gt = io::ground_truth_path_for(o.input.rawlog);
  if (!gt.empty()) in.truth = io::read_tum(gt);
  if (!o.input.map.empty()) {
    io::ImageMapOptions map_options;
    map_options.max_cells = o.input.max_map_cells;
    auto loaded = io::load_occupancy_grid(o.input.map, map_options);
    for (const auto& w : loaded.warnings) warn(w);
    in.grid = loaded.grid;
  }
  if (!o.input.tags.empty()) {
    in.tags = io::read_tags_csv(o.input.tags);
    if (o.correction.enabled() && in.tags->count(core::TagRole::kReference) == 0)
      throw Error(o.input.tags + ": no reference tag, but [correction] method = " + o.correction.method +
                  " corrects with them (set [correction] method = none to run without)");
  }
  if (!o.input.antennas.empty()) in.mounts = io::read_antennas_ini(o.input.antennas);
  core::Pose2D p;
  if (o.input.parse_initial_pose(p)) in.start = p;
  return in;
}

struct Trackers {
  std::vector<std::unique_ptr<tracking::Tracker>> all;
  const tracking::RfidTracker* rfid = nullptr;
  const tracking::IsarTracker* isar = nullptr;
  const tracking::ParticleFilterTracker* fused = nullptr;
  const tracking::Tracker* find(const std::string& name) const {
    for (const auto& t : all)
      if (t->name() == name) return t.get();
    return nullptr;
  }
};

Trackers make_trackers(const RunOptions& o, const Inputs& in, const std::function<void(const std::string&)>& warn) {
  Trackers tr;
  if (enabled(o, "odometry")) {
    // Dead reckoning is a baseline: from the true start when there is one.
    core::Pose2D start = in.truth ? in.truth->poses().front().pose : in.start.value_or(core::Pose2D{});
    if (!in.truth && !in.start) warn("odometry: no ground truth and a global start: dead reckoning from (0, 0, 0)");
    tr.all.push_back(std::make_unique<tracking::OdometryTracker>(start));
  }
  if (enabled(o, "lidar")) {
    if (!in.grid) throw Error("[input] map is required by the lidar tracker");
    if (in.start && in.grid->getPos(in.start->x, in.start->y) < 0.5f)
      warn("lidar: the initial pose lies in an occupied or unknown cell of the map");
    tr.all.push_back(std::make_unique<tracking::ParticleFilterTracker>("lidar", in.grid, o.filter, in.start));
  }
  const auto need_references = [&](const char* who) {
    if (!in.tags) throw Error(std::string("[input] tags is required by the ") + who + " tracker (its reference tags)");
    if (in.tags->count(core::TagRole::kReference) == 0)
      throw Error(o.input.tags + ": no reference tag: the " + who + " tracker needs tags of known position");
  };
  if (enabled(o, "rfid")) {
    need_references("rfid");
    auto rfid = std::make_unique<tracking::RfidTracker>(*in.tags, in.mounts, o.rfid, in.start);
    tr.rfid = rfid.get();
    tr.all.push_back(std::move(rfid));
  }
  if (enabled(o, "isar")) {
    need_references("isar");
    auto isar = std::make_unique<tracking::IsarTracker>(*in.tags, in.mounts, o.isar, o.rfid, in.start);
    tr.isar = isar.get();
    tr.all.push_back(std::move(isar));
  }
  if (enabled(o, "fused")) {
    if (!in.grid) throw Error("[input] map is required by the fused tracker");
    need_references("fused");
    auto fused = std::make_unique<tracking::ParticleFilterTracker>(
        "fused", in.grid, o.filter, in.start, tracking::RfidFusion{*in.tags, in.mounts, o.rfid, o.fusion});
    tr.fused = fused.get();
    tr.all.push_back(std::move(fused));
  }
  return tr;
}

// The one pass over the recording.
struct Recording {
  std::vector<core::RfidRead> reads;
  core::AntennaMounts mounts;
  std::size_t scans = 0, odometry = 0;
  double first_t = NAN, last_t = NAN;
  double seconds = 0.0;
  std::optional<RecordingHealth> health;
};

Recording track(const RunOptions& o, Trackers& trackers, const RunCallbacks& cb,
                const std::function<void(const std::string&)>& warn) {
  const auto t0 = Clock::now();
  Recording rec;
  io::RawlogReader reader(o.input.rawlog);
  io::RawlogEvent ev;
  std::size_t n = 0;
  core::ReadLog log;  // the tags' reads, packed while the filters run
  RecordingHealth& health = rec.health.emplace(o.input.max_odometry_speed, o.input.sensor_gap_s);
  // The trackers are independent given the events: they run at once, each
  // taking the events in order, while this thread reads on.
  std::vector<tracking::Tracker*> all;
  for (auto& tr : trackers.all) all.push_back(tr.get());
  TrackerFeed feed(all, o.execution.threads);
  const auto report = [&](double fraction) {
    if (cb.progress) cb.progress({"tracking", fraction, std::isnan(rec.first_t) ? 0.0 : rec.last_t - rec.first_t, "s"});
  };
  while (reader.next(ev)) {
    const double t = io::event_time(ev);
    if (std::isnan(rec.first_t)) rec.first_t = t, health.start(t);
    rec.last_t = t;
    if (std::holds_alternative<io::ScanEvent>(ev)) ++rec.scans, health.scan(t);
    if (auto* odo = std::get_if<io::OdometryEvent>(&ev)) ++rec.odometry, health.odometry(odo->sample);
    if (const auto* r = std::get_if<io::RfidEvent>(&ev)) {
      health.rfid(t, r->reads.size());
      log.append(r->reads);
      if (rec.mounts.empty()) rec.mounts = r->antennas;
    }
    feed.push(std::move(ev));
    if (++n % 200 == 0) report(reader.fraction_read());
  }
  feed.finish();
  // Every tracker is carried by the odometry: without it nothing is tracked.
  if (n == 0) throw Error(o.input.rawlog + ": no odometry, scan or RFID event: nothing to track");
  if (rec.odometry == 0)
    throw Error(o.input.rawlog + ": no odometry (CObservationOdometry or CActionRobotMovement2D): every tracker needs it");
  for (auto& tr : trackers.all) tr->finish();
  health.finish(rec.last_t);
  if (!health.jumps().empty())
    warn("odometry: " + std::to_string(health.jumps().size()) + " jumps faster than [input] max_odometry_speed removed");
  report(1.0);
  rec.reads = log.expand();
  if (reader.stats().time_regressions)
    warn(std::to_string(reader.stats().time_regressions) + " events older than the previous one of their sensor");
  rec.seconds = seconds_since(t0);
  return rec;
}

// summary.json lists at most this many spans, jumps, gaps of one kind; the counts are whole.
constexpr std::size_t kListed = 100;

Json spans(const std::vector<Span>& v) {
  Json a = Json::array();
  for (std::size_t i = 0; i < v.size() && i < kListed; ++i)
    a.push_back({{"from_s", v[i].from_s}, {"to_s", v[i].to_s}, {"seconds", v[i].to_s - v[i].from_s}});
  return a;
}

// What the sensors did: counts, silent spans, the odometry's still spans and
// the jumps taken out of it.
Json recording_json(const Recording& rec) {
  const RecordingHealth& h = *rec.health;
  const auto sensor = [&](const RecordingHealth::Sensor& s, const char* count_name) {
    Json j;
    j[count_name] = s.events;
    j["n_gaps"] = s.gaps.size();
    j["gaps"] = spans(s.gaps);
    return j;
  };
  Json j;
  j["duration_s"] = number(std::isnan(rec.first_t) ? std::nullopt : std::optional<double>(rec.last_t - rec.first_t));
  j["gap_s"] = h.gap_s();
  Json odo = sensor(h.odometry_sensor(), "samples");
  odo["n_still_spans"] = h.still_spans().size();
  odo["still_spans"] = spans(h.still_spans());
  odo["n_jumps_removed"] = h.jumps().size();
  Json jumps = Json::array();
  for (std::size_t i = 0; i < h.jumps().size() && i < kListed; ++i)
    jumps.push_back({{"at_s", h.jumps()[i].at_s}, {"step_m", h.jumps()[i].step_m}});
  odo["jumps_removed"] = jumps;
  j["odometry"] = odo;
  j["lidar"] = sensor(h.lidar(), "scans");
  j["rfid"] = sensor(h.rfid_sensor(), "reads");
  return j;
}

// The RFID tracker's own figures: its segment estimates and what it refused.
Json segments_json(const rfid::EstimatorCounts& c) {
  Json rejected = Json::object();
  for (const auto& [why, count] : c.rejected) rejected[why] = count;
  std::size_t n_rejected = 0;
  for (const auto& [why, count] : c.rejected) n_rejected += count;
  Json j;
  j["accepted"] = c.accepted;
  j["rejected"] = n_rejected;
  j["rejected_by_reason"] = rejected;
  j["global_attempts"] = c.global_attempts;
  j["global_fixes"] = c.global_fixes;
  j["lost"] = c.lost;
  j["last_global_margin"] = number(c.global_attempts ? std::optional<double>(c.last_margin) : std::nullopt);
  j["tags_left_out"] = c.tags_left_out;
  j["travel_scaled"] = c.travel_scaled;
  j["reads_unknown_epc"] = c.reads_unknown_epc;
  j["reads_target"] = c.reads_target;
  j["reads_unplaced"] = c.reads_unplaced;
  return j;
}

// The ISAR-SAR tracker's own figures: its steps, its reads and the loop's candidates.
Json isar_json(const tracking::IsarTracker& t) {
  const auto& isar = t.isar();
  const auto& chosen = isar.candidates()[isar.chosen()];
  Json j, followed = Json::object(), reads, loop = Json::array();
  std::size_t n_followed = 0;
  for (const auto& [why, count] : chosen.steps.followed) followed[why] = count, n_followed += count;
  j["steps"] = chosen.steps.steps;
  j["matched"] = chosen.steps.matched;
  j["followed_odometry"] = n_followed;
  j["followed_by_reason"] = followed;
  const auto& r = isar.read_counts();
  reads["used"] = r.used;
  reads["unknown_epc"] = r.unknown_epc;
  reads["target"] = r.target;
  reads["unplaced"] = r.unplaced;
  reads["before_start"] = r.before_start;
  reads["late"] = r.late;
  j["reads"] = reads;
  for (const auto& c : isar.candidates()) {
    Json e;
    e["length_range_m"] = c.length_range;
    e["heading_range_deg"] = c.heading_range * 180.0 / M_PI;
    e["matched"] = c.steps.matched;
    e["references_located"] = c.references_located;
    e["sar_reference_error_m"] = number(c.sar_error_m);
    e["chosen"] = c.chosen;
    loop.push_back(e);
  }
  j["loop"] = loop;
  Json refinements = Json::array();
  for (const auto& r : isar.refinements()) {
    Json e;
    e["iterations"] = r.iterations;
    e["stopped_by"] = r.stopped_by;
    e["objective_gain"] = number(r.objective_gain);
    e["reads"] = r.reads;
    e["links"] = r.links;
    e["free_boundaries"] = r.free_boundaries;
    refinements.push_back(e);
  }
  j["refinements"] = refinements;
  j["global_start"] = t.global_start() ? segments_json(*t.global_start()) : Json(nullptr);
  return j;
}

// A map cell the scans see through in this many scans (2 s at 5 Hz) is no
// stray ray; this many such cells together (25 cm of an obstacle's face at
// 5 cm cells) are an obstacle the map has and the world has not.
constexpr unsigned kSeenThroughScans = 10;
constexpr std::size_t kSeenThroughCells = 5;

Json scan_map_json(const lidar::ScanMapSummary& m) {
  Json j;
  j["scans"] = m.scans;
  j["rays"] = m.rays;
  j["matched_share"] = m.share(m.matched);
  j["short_share"] = m.share(m.short_of_map);
  j["through_share"] = m.share(m.through_map);
  j["min_scans"] = m.min_scans;
  j["persistent_cells"] = m.persistent_cells;
  j["cluster_cells"] = m.cluster_cells;
  j["cluster_box_m"] = m.cluster_box ? Json(*m.cluster_box) : Json(nullptr);
  return j;
}

std::string seen_through_warning(const std::string& tracker, const lidar::ScanMapSummary& m) {
  const auto& b = *m.cluster_box;
  std::ostringstream w;
  w << std::fixed << std::setprecision(2) << tracker << ": the scans see through the map's obstacle at x " << b[0]
    << ".." << b[2] << ", y " << b[1] << ".." << b[3] << " m (" << m.cluster_cells << " cells, each in "
    << m.min_scans << "+ scans): the map has something the world no longer has there (an obstacle removed, a door "
    << "open), or the track is off";
  return w.str();
}

// A tracker's spans without a pose into its summary entry; those after its
// first pose that a silent odometry does not explain (it stops every
// tracker, and "recording" says so) are warnings too, the first kWarned of
// them. The span before the first pose is a start being searched for (a
// global start), not a loss: summary.json lists it, and a start never found
// is warn_never_fixed's.
void report_pose_gaps(const char* tracker, const core::Trajectory& t, const Recording& rec, double gap_s, Json& j,
                      const std::function<void(const std::string&)>& warn) {
  const std::vector<Span> gaps = std::isnan(rec.first_t) ? std::vector<Span>{}
                                                          : pose_gaps(t, rec.first_t, rec.last_t, gap_s);
  j["n_gaps"] = gaps.size();
  j["gaps"] = spans(gaps);
  const auto& odometry_gaps = rec.health->odometry_sensor().gaps;
  const auto odometry_silent = [&](const Span& g) {
    return std::any_of(odometry_gaps.begin(), odometry_gaps.end(),
                       [&](const Span& q) { return q.from_s <= g.from_s + gap_s && q.to_s >= g.to_s - gap_s; });
  };
  constexpr std::size_t kWarned = 3;
  std::size_t lost = 0;
  const double first_pose_s = t.empty() ? INFINITY : t.start_time() - rec.first_t;
  for (const Span& g : gaps) {
    if (g.to_s <= first_pose_s || odometry_silent(g) || ++lost > kWarned) continue;
    std::ostringstream w;
    w << std::fixed << std::setprecision(1) << tracker << ": no pose for " << g.to_s - g.from_s << " s (" << g.from_s
      << " to " << g.to_s << " s after the start): lost there";
    warn(w.str());
  }
  if (lost > kWarned)
    warn(std::string(tracker) + ": " + std::to_string(lost - kWarned) + " more spans without a pose (summary.json)");
}

// An RFID estimator that accepted no segment pose in the whole run: the rfid
// tracker's trajectory is then the odometry's dead reckoning, the fused filter
// had no tag to weigh, and nothing else says so.
void warn_never_fixed(const char* tracker, const rfid::EstimatorCounts& c,
                      const std::function<void(const std::string&)>& warn) {
  if (c.accepted > 0 || c.segments == 0) return;
  std::string top;
  std::size_t most = 0;
  for (const auto& [why, n] : c.rejected)
    if (n > most) most = n, top = why;
  const std::string consequence = std::string(tracker) == "rfid" ? "its trajectory is the odometry's"
                                                                  : "the fused filter had no RFID pose to weigh";
  // The rule behind the two reasons a reader's rate, the robot's speed or the
  // tags' density decide, so that a user of another reader finds the key.
  static const std::map<std::string, std::string> rules{
      {"too few reference reads in the segment", "; a segment ([segment] length_m of travel) needs [segment] min_reads reference reads (at least one)"},
      {"too little information in the segment's reads",
       "; a segment's reads ([segment] length_m of travel) need [segment] min_information times the odometry's across the window"},
      {"too few reference tags in the window", "; the window ([window] length_m) needs [segment] min_tags reference tags"}};
  const auto rule = rules.find(top);
  warn(std::string(tracker) + ": no RFID segment pose accepted in the whole run (" + std::to_string(c.segments) +
       " segments, most rejected as '" + top + "': " + std::to_string(most) + "): " + consequence +
       (rule != rules.end() ? rule->second : ""));
}

// Trajectories written, errors against the truth: summary "trackers" and metrics.csv.
struct Scores {
  Json trackers = Json::object();
  std::string metrics_csv;
};

Scores score_trackers(const Trackers& trackers, const Inputs& in, const Recording& rec, double gap_s,
                      const fs::path& dir, const std::function<void(const std::string&)>& warn) {
  Scores s;
  std::ostringstream metrics;
  metrics << "tracker,ate_rmse_m,ate_mean_m,ate_median_m,ate_p95_m,ate_max_m,final_error_m,yaw_rmse_deg,coverage\n";
  for (const char* name : kTrackerOrder) {
    const tracking::Tracker* tr = trackers.find(name);
    if (!tr || tr->trajectory().empty()) {
      if (tr) warn(std::string(name) + " tracker produced no pose");
      s.trackers[name] = nullptr;
      continue;
    }
    for (const auto& [w, count] : tr->report().warnings) warn(std::string(name) + ": " + w + " (" + std::to_string(count) + ")");
    io::write_tum((dir / "trajectories" / (std::string(name) + ".tum")).string(), tr->trajectory());
    std::optional<eval::TrajectoryErrors> e;
    if (in.truth) e = eval::trajectory_errors(tr->trajectory(), *in.truth, gap_s);
    Json j;
    for (const char* k : {"ate_rmse_m", "ate_mean_m", "ate_p95_m", "ate_mean_after_1m_m", "final_error_m", "yaw_rmse_deg", "coverage"})
      j[k] = nullptr;
    if (e) {
      j["ate_rmse_m"] = e->ate_rmse;
      j["ate_mean_m"] = e->ate_mean;
      j["ate_p95_m"] = e->ate_p95;
      j["ate_mean_after_1m_m"] = number(e->ate_mean_after_1m);
      j["final_error_m"] = e->final_error;
      j["yaw_rmse_deg"] = e->yaw_rmse_deg;
      j["coverage"] = e->coverage;
      metrics << name << std::fixed << std::setprecision(4) << ',' << e->ate_rmse << ',' << e->ate_mean << ','
              << e->ate_median << ',' << e->ate_p95 << ',' << e->ate_max << ',' << e->final_error << ','
              << e->yaw_rmse_deg << ',' << e->coverage << '\n';
    } else {
      metrics << name << ",,,,,,,,\n";
    }
    j["relocalizations"] = tr->report().relocalizations;
    j["seconds"] = tr->report().seconds;
    report_pose_gaps(name, tr->trajectory(), rec, gap_s, j, warn);
    if (trackers.rfid == tr) {
      j["segments"] = segments_json(trackers.rfid->counts());
      warn_never_fixed(name, trackers.rfid->counts(), warn);
    }
    if (trackers.isar == tr) j["isar"] = isar_json(*trackers.isar);
    if (const auto* pf = dynamic_cast<const tracking::ParticleFilterTracker*>(tr)) {
      const lidar::ScanMapSummary m = pf->scan_map(kSeenThroughScans);
      j["scan_map"] = scan_map_json(m);
      if (m.cluster_cells >= kSeenThroughCells) warn(seen_through_warning(name, m));
    }
    if (trackers.fused == tr) {
      const auto& f = *trackers.fused->fusion_counts();
      Json poses;
      poses["used"] = f.used;
      poses["down_weighted"] = f.down_weighted;
      poses["rejected_gate"] = f.rejected_gate;
      poses["injected"] = f.injected;
      poses["refused_by_lidar"] = f.refused_by_lidar;
      poses["moved_along_blind_axis"] = f.moved_along_blind_axis;
      poses["seeded_from_rfid"] = f.seeded_from_rfid;
      j["rfid_poses"] = poses;
      j["segments"] = segments_json(*trackers.fused->rfid_counts());
      warn_never_fixed(name, *trackers.fused->rfid_counts(), warn);
    }
    s.trackers[name] = j;
  }
  if (in.truth) io::write_tum((dir / "trajectories" / "ground_truth.tum").string(), *in.truth);
  s.metrics_csv = metrics.str();
  return s;
}

report::Color tracker_color(const std::string& name) {
  if (name == "odometry") return {120, 120, 120};
  if (name == "lidar") return {20, 90, 220};
  if (name == "rfid") return {230, 120, 0};
  if (name == "isar") return {0, 160, 160};
  return {150, 30, 170};  // fused
}

// The odometry's noise for the trajectory refinement: the robot's, as the
// run configuration states it in [filter] (a walk with time); where it
// states none, the RFID estimator's walk with travel ([segment]).
correction::OdometryNoiseModel odometry_noise(const RunOptions& o) {
  correction::OdometryNoiseModel n;
  n.time_xy = o.filter.motion_time_std_xy;
  n.time_yaw = o.filter.motion_time_std_yaw;
  if (n.time_xy == 0 && n.time_yaw == 0) n.travel_xy = o.rfid.segment.odometry_std_xy, n.travel_yaw = o.rfid.segment.odometry_std_yaw;
  return n;
}

// The summary's "corrected.trajectory": what the refinement did and the
// targets localized from the refined path.
template <typename Stats>
Json trajectory_json(const correction::TrajectoryCorrection& tc, const std::vector<double>& errors, const Stats& stats) {
  const auto& r = tc.refinement;
  Json j;
  j["refined"] = r.refined;
  j["used"] = tc.used;
  j["reason"] = tc.used ? Json(nullptr) : Json(tc.reason);
  stats(errors, j);
  j["n_knots"] = r.n_knots;
  j["n_references"] = r.references.size();
  Json rejected = Json::array();
  for (const auto& [epc, rms] : r.rejected) rejected.push_back({{"epc", epc}, {"phase_rms_rad", rms}});
  j["references_rejected"] = rejected;
  j["n_reads"] = r.n_reads;
  j["n_links_cut"] = r.n_links_cut;
  j["phase_rms_before_rad"] = r.refined ? Json(r.rms_before) : Json(nullptr);
  j["phase_rms_after_rad"] = r.refined ? Json(r.rms_after) : Json(nullptr);
  j["iterations"] = r.iterations;
  j["prior_std_xy_m"] = r.refined ? Json(r.prior_std_xy) : Json(nullptr);
  if (tc.held_out) {
    j["held_out"] = {{"n", tc.held_out->n}, {"folds", tc.held_out->folds}, {"raw_m", tc.held_out->raw_m},
                     {"refined_m", tc.held_out->refined_m},
                     {"local_m", number(tc.held_out->local_m)}};
  } else {
    j["held_out"] = nullptr;
  }
  return j;
}

// The correction whose estimates a trajectory's corrected figures show:
// the configured one, but the local one where method = trajectory did not
// use its refined path (corrected.trajectory.reason says why).
std::string applied_correction(const std::string& method, const correction::CorrectionResult* corr) {
  return method == "trajectory" && !(corr && corr->refined()) ? "local" : method;
}

// One trajectory's tags on the map: true positions, estimates with an
// error line from the truth, and the corrected estimates.
void draw_tags(const std::shared_ptr<mrpt::maps::COccupancyGridMap2D>& grid, const tracking::Tracker& tr,
               const std::vector<rfid::TagResult>& results, const std::optional<correction::CorrectionResult>& corr,
               const std::string& method, double gap_s, const fs::path& file) {
  if (!grid) return;
  report::MapCanvas canvas(*grid);
  const std::string applied = applied_correction(method, corr ? &*corr : nullptr);
  canvas.title("relock run: tags from the " + tr.name() + " trajectory, before and after " + applied + " correction");
  canvas.path(tr.trajectory(), tracker_color(tr.name()), 1, gap_s);
  const report::Color ref{200, 30, 30}, target{30, 150, 60}, est{20, 20, 20}, corrected{230, 120, 0}, err{220, 0, 0},
      refined{140, 80, 20};  // brown: no tracker's colour, not the estimates' black
  const bool show_refined = method == "trajectory" && corr && corr->refined();
  if (show_refined) canvas.path(corr->trajectory->refinement.trajectory, refined, 1);
  const auto& fixed = corr ? corr->corrected(method) : std::map<std::string, Eigen::Vector3d>{};
  for (const auto& r : results) {
    if (r.tag.has_xy()) canvas.marker(*r.tag.x, *r.tag.y, r.tag.role == core::TagRole::kReference ? ref : target,
                                      r.tag.role == core::TagRole::kReference);
    if (r.estimate.status == rfid::TagStatus::kNotLocated || r.tag.role != core::TagRole::kTarget) continue;
    const Eigen::Vector3d& p = r.estimate.position;
    if (r.tag.has_xy()) canvas.line(*r.tag.x, *r.tag.y, p.x(), p.y(), err);
    canvas.disc(p.x(), p.y(), 0.02, est);
    if (const auto it = fixed.find(r.tag.epc); it != fixed.end()) canvas.disc(it->second.x(), it->second.y(), 0.02, corrected);
  }
  std::vector<std::pair<std::string, report::Color>> legend{{tr.name() + " trajectory", tracker_color(tr.name())}};
  if (show_refined) legend.push_back({"refined on the reference phases", refined});
  legend.insert(legend.end(), {{"reference tag", ref},
                               {"target tag (true)", target},
                               {"target estimate", est},
                               {"after " + applied + " correction", corrected},
                               {"error (true to estimate)", err}});
  canvas.legend(legend);
  canvas.save_png(file.string());
}

// The tags localized from one trajectory, kept for the figures.
struct TrackerTags {
  const tracking::Tracker* tracker = nullptr;
  std::vector<rfid::TagResult> results;
  std::vector<double> errors, corrected_errors;  // of the located targets with a known position
  std::string corrected_by;                      // the correction corrected_errors are of
};

struct TagsStage {
  Json json = Json::object();  // the summary's "tags"
  std::vector<TrackerTags> per_tracker;
  double per_tag_ms = NAN;
  Json correction_timing = Json::object();  // the summary's timing.trajectory_correction (times vary run to run)
};

// Tags localized from each trajectory: tags_<tracker>.csv and the summary's "tags".
TagsStage localize_tags(const RunOptions& o, const Trackers& trackers, const Inputs& in, const Recording& rec,
                        const core::AntennaMounts& mounts, const fs::path& dir, const RunCallbacks& cb,
                        const std::function<void(const std::string&)>& warn) {
  TagsStage stage;
  Json& tags_json = stage.json;
  if (rec.reads.empty() || !in.tags) return stage;
  if (mounts.empty()) {
    warn("no antenna mounts (rawlog or [input] antennas): tags not localized");
    return stage;
  }
  rfid::TagLocalizationOptions to;
  to.method = rfid::parse_tag_method(o.tags.method);
  std::vector<const tracking::Tracker*> tracked;
  for (const auto& tr : trackers.all)
    if (tr->trajectory().size() >= 2) tracked.push_back(tr.get());
  // The trajectories share the [run] threads; a holographic search inside
  // each gets its share rather than every core again.
  to.holographic.threads = static_cast<unsigned>(
      std::max<std::size_t>(1, core::resolve_threads(o.execution.threads) / std::max<std::size_t>(1, tracked.size())));
  // The trajectories' tags are independent of each other: localized on
  // every core, then written in the trackers' order (the same files and
  // figures whatever the number of cores).
  std::vector<std::vector<rfid::TagResult>> localized(tracked.size());
  std::vector<std::vector<io::TagResultRow>> table(tracked.size());  // the summary's errors are the table's
  std::vector<std::optional<correction::CorrectionResult>> corrections(tracked.size());
  const auto corrected_error = [](const std::map<std::string, Eigen::Vector3d>& c, const rfid::TagResult& r) {
    const auto it = c.find(r.tag.epc);
    return it == c.end() ? std::optional<double>() : rfid::position_error(r.tag, it->second);
  };
  std::vector<std::atomic<std::size_t>> done(tracked.size());
  std::atomic<std::size_t> per_trajectory{0};
  if (cb.progress) cb.progress({"tags", 0.0, 0.0, "tags"});
  core::run_tasks(
      tracked.size(), o.execution.threads,
      [&](std::size_t k) {
        const tracking::Tracker* tr = tracked[k];
        const std::vector<rfid::TagResult>& results = localized[k] = rfid::locate_tags(
            rec.reads, tr->trajectory(), mounts, *in.tags, to,
            [&, k](std::size_t d, std::size_t total) { done[k] = d, per_trajectory = total; });
        // Its correction, table and picture too: they need only this trajectory's tags.
        auto& rows = table[k];
        rows = rfid::result_rows(results);
        auto& corr = corrections[k] = o.correction.enabled()
                                          ? correction::correct_drift(results, tr->trajectory(), o.correction)
                                          : std::nullopt;
        if (corr && o.correction.method == "trajectory") {
          // The refinement keeps the odometry's local shape (its noise is
          // the robot's); without an odometry track, the trajectory's own.
          const tracking::Tracker* odo = trackers.find("odometry");
          const core::Trajectory& shape = odo && odo->trajectory().size() >= 2 ? odo->trajectory() : tr->trajectory();
          corr->trajectory = correction::correct_trajectory(*corr, tr->trajectory(), shape, rec.reads, mounts, *in.tags,
                                                            odometry_noise(o), o.correction, to, results);
        }
        if (corr)
          for (std::size_t i = 0; i < rows.size(); ++i)
            if (results[i].tag.role == core::TagRole::kTarget)
              rows[i].error_corrected = corrected_error(corr->corrected(o.correction.method), results[i]);
        io::write_tag_results((dir / ("tags_" + tr->name() + ".csv")).string(), rows);
        draw_tags(in.grid, *tr, results, corr, o.correction.method, o.input.sensor_gap_s, dir / "images" / ("tags_" + tr->name() + ".png"));
      },
      [&] {
        std::size_t sum = 0;
        for (const auto& d : done) sum += d;
        if (cb.progress && per_trajectory)
          cb.progress({"tags", static_cast<double>(sum) / (per_trajectory * tracked.size()), static_cast<double>(sum), "tags"});
      });
  if (cb.progress) cb.progress({"tags", 1.0, static_cast<double>(per_trajectory * tracked.size()), "tags"});
  for (std::size_t k = 0; k < tracked.size(); ++k) {
    const tracking::Tracker* tr = tracked[k];
    std::vector<rfid::TagResult>& results = localized[k];
    const auto& rows = table[k];
    const auto& corr = corrections[k];
    // Target errors of the located targets: raw, and after each correction.
    std::vector<double> err, err_mean, err_local, err_trajectory;
    std::size_t targets = 0, located = 0;
    double secs = 0;
    for (const auto& r : results) secs += r.seconds;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      if (rows[i].role != "target") continue;
      ++targets;
      if (rows[i].status != "located") continue;
      ++located;
      if (rows[i].error) err.push_back(*rows[i].error);
      if (!corr) continue;
      if (const auto e = corrected_error(corr->mean_corrected, results[i])) err_mean.push_back(*e);
      if (const auto e = corrected_error(corr->local_corrected, results[i])) err_local.push_back(*e);
      if (corr->trajectory)
        if (const auto e = corrected_error(corr->trajectory->corrected, results[i])) err_trajectory.push_back(*e);
    }
    if (!results.empty()) stage.per_tag_ms = 1e3 * secs / results.size();
    const std::vector<double>& err_configured = o.correction.method == "mean"             ? err_mean
                                                : corr && corr->refined() ? err_trajectory
                                                                          : err_local;
    const auto stats = [](const std::vector<double>& v, Json& j) {
      double mean = 0;
      for (double x : v) mean += x;
      const bool any = !v.empty();
      j["mean_error_m"] = number(any ? std::optional<double>(mean / v.size()) : std::nullopt);
      j["median_error_m"] = number(any ? std::optional<double>(eval::percentile(v, 0.5)) : std::nullopt);
      j["p95_error_m"] = number(any ? std::optional<double>(eval::percentile(v, 0.95)) : std::nullopt);
    };
    Json j;
    j["method"] = o.tags.method;
    j["n_targets"] = targets;
    j["n_located"] = located;
    stats(err, j);
    if (corr) {
      Json c, by_mean, by_local;
      c["method"] = o.correction.method;
      stats(err_configured, c);
      stats(err_mean, by_mean);
      stats(err_local, by_local);
      c["n_references"] = corr->references.size();
      c["n_references_rejected"] = corr->rejected.size();
      Json rejected = Json::array();
      for (const auto& r : corr->rejected) rejected.push_back({{"epc", r.reference.epc}, {"residual_m", r.residual_m}});
      c["references_rejected"] = rejected;
      c["mean_reference_error_m"] = {corr->mean_error.x(), corr->mean_error.y(), corr->mean_error.z()};
      c["local_rotation_prior_m2"] = number(corr->rotation_prior_m2);  // null: a constant local field
      c["mean"] = by_mean;
      c["local"] = by_local;
      if (corr->trajectory) {
        c["trajectory"] = trajectory_json(*corr->trajectory, err_trajectory, stats);
        const auto& tc = *corr->trajectory;
        stage.correction_timing[tr->name()] = {{"total_s", tc.seconds}, {"refine_s", tc.refine_seconds},
                                               {"localize_s", tc.locate_seconds}, {"held_out_s", tc.held_out_seconds}};
      }
      if (corr->leave_one_out) {
        Json loo;
        loo["n"] = corr->leave_one_out->n;
        loo["raw_m"] = corr->leave_one_out->raw_m;
        loo["mean_m"] = corr->leave_one_out->mean_m;
        loo["local_m"] = corr->leave_one_out->local_m;
        c["leave_one_out"] = loo;
      } else {
        c["leave_one_out"] = nullptr;
      }
      j["corrected"] = c;
    } else {
      j["corrected"] = nullptr;
    }
    tags_json[tr->name()] = j;
    stage.per_tracker.push_back({tr, std::move(results), std::move(err), err_configured,
                                 applied_correction(o.correction.method, corr ? &*corr : nullptr)});
  }
  return stage;
}

// A tracker's path breaks where it gave no pose for gap_s ([input] sensor_gap_s, as summary.json's gaps).
void draw_map(const Trackers& trackers, const Inputs& in, double gap_s, const fs::path& dir) {
  if (!in.grid) return;
  report::MapCanvas canvas(*in.grid);
  canvas.title("relock run: trajectories");
  std::vector<std::pair<std::string, report::Color>> legend;
  // Good trackers lie on top of each other: each path is drawn narrower than
  // the one before, so that every one stays visible at its edges. 4 px a
  // step (2 px edges): 1 px edges are blended away by the antialiasing
  // wherever the paths on top are off by a pixel (lab_desks' lidar under
  // the filtered rfid track, 1-2 cm apart: its colour at 161 of 203 poses;
  // 3 px: the same).
  constexpr int kStep = 4;
  int thickness = 2;
  for (const char* name : kTrackerOrder) thickness += trackers.find(name) ? kStep : 0;
  if (in.truth) {
    canvas.path(*in.truth, {0, 0, 0}, thickness);
    legend.push_back({"ground truth", {0, 0, 0}});
  }
  for (const char* name : kTrackerOrder) {
    const tracking::Tracker* tr = trackers.find(name);
    if (!tr) continue;
    thickness -= kStep;
    if (tr->trajectory().size() > 1) canvas.path(tr->trajectory(), tracker_color(name), thickness, gap_s);
    legend.push_back({name, tracker_color(name)});
  }
  if (in.tags) {
    const report::Color ref{200, 30, 30}, target{30, 150, 60};
    for (const auto& t : in.tags->tags())
      if (t.has_xy()) canvas.marker(*t.x, *t.y, t.role == core::TagRole::kReference ? ref : target, t.role == core::TagRole::kReference);
    legend.push_back({"reference tag", ref});
    legend.push_back({"target tag (true position)", target});
  }
  canvas.legend(legend);
  canvas.save_png((dir / "images" / "map_trajectories.png").string());
}

// Position error against travelled distance, one line per tracker, broken
// where it gave no pose for gap_s.
void draw_error_plot(const Trackers& trackers, const Inputs& in, double gap_s, const fs::path& dir) {
  if (!in.truth) return;
  std::vector<report::Series> series;
  std::vector<double> p95;
  double worst = 0;
  for (const char* name : kTrackerOrder) {
    const tracking::Tracker* tr = trackers.find(name);
    if (!tr || tr->trajectory().empty()) continue;
    report::Series s{name, tracker_color(name), eval::error_along_path(tr->trajectory(), *in.truth, gap_s)};
    std::vector<double> e;
    for (const auto& pt : s.points)
      if (std::isfinite(pt.second)) e.push_back(pt.second), worst = std::max(worst, pt.second);
    if (e.empty()) continue;
    p95.push_back(eval::percentile(e, 0.95));
    series.push_back(std::move(s));
  }
  if (series.empty()) return;
  // A tracker gone astray must not flatten the others: clip at twice the
  // median tracker's p95 (at least 10 cm), and say so.
  const double clip = std::max(0.1, 2.0 * eval::percentile(p95, 0.5));
  const bool clipped = worst > clip;
  std::ostringstream t;
  t << "relock run: position error against travelled distance";
  if (clipped) t << " (clipped at " << std::setprecision(2) << clip << " m)";
  report::write_line_plot((dir / "images" / "error_vs_distance.png").string(), t.str(), "travelled distance (m)",
                          "position error (m)", series, clipped ? clip : 0.0);
}

// The distribution of target-tag errors, per trajectory: raw (solid) and
// after the configured correction (dashed).
void draw_error_cdf(const RunOptions& o, const TagsStage& stage, const fs::path& dir) {
  std::vector<report::Series> series;
  std::vector<double> p95;
  for (const auto& t : stage.per_tracker)
    if (!t.errors.empty()) p95.push_back(eval::percentile(t.errors, 0.95));
  if (p95.empty()) return;
  // The best trajectory sets the scale (three times its p95): the ones gone
  // astray run off the right edge at the share they have reached there,
  // instead of squeezing the good ones against the axis.
  const double x_max = std::max(0.05, 3.0 * *std::min_element(p95.begin(), p95.end()));
  const auto cdf = [&](std::vector<double> e, const std::string& name, const report::Color& c, report::LineStyle style) {
    std::sort(e.begin(), e.end());
    report::Series s{name, c, {{0.0, 0.0}}, style};
    for (std::size_t i = 0; i < e.size(); ++i) {
      if (e[i] > x_max) {
        s.points.push_back({x_max, static_cast<double>(i) / e.size()});
        break;
      }
      s.points.push_back({e[i], static_cast<double>(i) / e.size()});
      s.points.push_back({e[i], static_cast<double>(i + 1) / e.size()});
    }
    if (s.points.back().second >= 1.0) s.points.push_back({x_max, 1.0});
    series.push_back(std::move(s));
  };
  for (const auto& t : stage.per_tracker) {
    if (t.errors.empty()) continue;
    const std::string name = t.tracker->name();
    cdf(t.errors, name, tracker_color(name), report::LineStyle::kSolid);
    if (!t.corrected_errors.empty())
      cdf(t.corrected_errors, name + ", " + t.corrected_by + "-corrected", tracker_color(name), report::LineStyle::kDashed);
  }
  report::PlotAxes axes;
  std::ostringstream title;
  title << "relock run: target-tag errors (" << o.tags.method << "), cumulative, up to " << std::setprecision(2) << x_max << " m";
  axes.title = title.str();
  axes.x_label = "position error (m)";
  axes.y_label = "fraction of located targets";
  report::write_plot((dir / "images" / "tag_error_cdf.png").string(), axes, series);
}

// For the best trajectory (fused, else lidar, rfid, odometry): the phase
// curves of the three best-read located targets, and the holographic score
// around the best-read one.
void draw_tag_figures(const TagsStage& stage, const Recording& rec, const core::AntennaMounts& mounts,
                      const fs::path& dir, unsigned threads, const std::function<void(const std::string&)>& warn) {
  const TrackerTags* best = nullptr;
  for (const char* name : {"fused", "lidar", "rfid", "odometry"})
    for (const auto& t : stage.per_tracker)
      if (!best && t.tracker->name() == name) best = &t;
  if (!best) return;
  std::vector<const rfid::TagResult*> located;
  for (const auto& r : best->results)
    if (r.tag.role == core::TagRole::kTarget && r.estimate.status == rfid::TagStatus::kLocated) located.push_back(&r);
  if (located.empty()) return;
  std::stable_sort(located.begin(), located.end(),
                   [](const auto* a, const auto* b) { return a->estimate.n_reads > b->estimate.n_reads; });
  located.resize(std::min<std::size_t>(located.size(), 3));
  // Only the drawn tags' reads are placed on the trajectory.
  std::set<std::string> drawn;
  for (const auto* r : located) drawn.insert(r->tag.epc);
  std::vector<core::RfidRead> theirs;
  for (const auto& r : rec.reads)
    if (drawn.count(r.epc)) theirs.push_back(r);
  const auto reads = rfid::assemble_tag_reads(theirs, best->tracker->trajectory(), mounts);
  for (std::size_t k = 0; k < located.size(); ++k) {
    const rfid::TagResult& r = *located[k];
    const auto it = reads.find(r.tag.epc);
    if (it == reads.end()) continue;
    std::ostringstream title;
    title << "tag " << r.tag.epc << " from the " << best->tracker->name() << " trajectory";
    const auto error = rfid::position_error(r.tag, r.estimate.position);
    if (error) title << ", error " << std::fixed << std::setprecision(1) << 100.0 * *error << " cm";
    try {
      report::write_phase_curves((dir / "images" / ("phase_" + r.tag.epc + ".png")).string(), title.str(), it->second,
                                 r.estimate.position);
      if (k == 0) {
        std::optional<Eigen::Vector3d> truth;
        if (r.tag.has_xy()) truth = Eigen::Vector3d(*r.tag.x, *r.tag.y, r.estimate.position.z());
        rfid::HolographicOptions holographic;
        holographic.threads = threads;
        report::write_holographic_map((dir / "images" / ("holographic_" + r.tag.epc + ".png")).string(),
                                      "holographic score of " + title.str(), it->second, r.estimate.position, truth,
                                      holographic);
      }
    } catch (const Error& e) {
      warn(std::string("tag figures: ") + e.what());
    }
  }
}

// The median time of one segment fit (global starts, and segments with no
// reads to fit, apart), ms.
std::optional<double> per_segment_fit_ms(const Trackers& trackers) {
  if (!trackers.rfid) return std::nullopt;
  std::vector<double> ms;
  for (const auto& e : trackers.rfid->estimates())
    if (!e.global && e.n_reads > 0) ms.push_back(1e3 * e.seconds);
  if (ms.empty()) return std::nullopt;
  return eval::percentile(ms, 0.5);
}

// The map-based tracks against the poses the reference tags alone fix (the
// RFID tracker's accepted segments): no ground truth needed, so a map in
// another frame than the tag survey, a track that slipped once, a lost
// track and an RFID tracker astray are told apart on real recordings too.
Json agreement_json(const Trackers& trackers, double disagree_m, double gap_s, double first_t,
                    const std::function<void(const std::string&)>& warn) {
  if (!trackers.rfid) return nullptr;
  Json out = Json::object();
  core::Trajectory reference;
  for (const auto& e : trackers.rfid->estimates())
    if (e.accepted && (reference.empty() || e.t > reference.end_time())) reference.push_back({e.t, e.pose});
  std::vector<std::pair<std::string, const core::Trajectory*>> tracks;
  for (const char* name : {"lidar", "fused"})
    if (const tracking::Tracker* tr = trackers.find(name)) tracks.emplace_back(name, &tr->trajectory());
  const auto verdicts = eval::diagnose_agreement(tracks, reference, disagree_m, 10, gap_s);
  const double t0 = std::isfinite(first_t) ? first_t : reference.empty() ? 0.0 : reference.start_time();
  std::vector<std::string> astray;
  for (const auto& [name, a] : verdicts) {
    if (!a) {
      out[name] = nullptr;
      continue;
    }
    Json j;
    j["n_rfid_poses"] = a->n;
    j["offset_m"] = {a->offset_x, a->offset_y};
    j["yaw_offset_deg"] = a->yaw_offset * 180.0 / M_PI;
    j["median_distance_m"] = a->median_distance;
    j["spread_m"] = a->spread;
    j["disagrees"] = a->disagrees;
    j["constant_offset"] = a->constant_offset;
    j["shape"] = eval::to_string(a->shape);
    j["onset_s"] = number(std::isfinite(a->onset_t) ? std::optional<double>(a->onset_t - t0) : std::nullopt);
    j["late_offset_m"] = {a->late_offset_x, a->late_offset_y};
    j["late_spread_m"] = a->late_spread;
    j["explained"] = a->explained;
    j["references_astray"] = a->references_astray;
    j["frame_rotation_deg"] = number(a->frame_rotation * 180.0 / M_PI);
    j["frame_residual_m"] = number(a->frame_residual);
    out[name] = j;
    if (!a->disagrees) continue;
    if (a->references_astray) {
      astray.push_back(name);
      continue;
    }
    std::ostringstream w;
    w << std::fixed << std::setprecision(2) << name << " track and the RFID segment poses disagree: ";
    switch (a->shape) {
      case eval::AgreementShape::kFrame:
        if (!a->rotated_frame)
          w << "offset (" << a->offset_x << ", " << a->offset_y << ") m, " << std::setprecision(1)
            << a->yaw_offset * 180.0 / M_PI << " deg from the first pose on, the same along the path (spread "
            << std::setprecision(2) << a->spread << " m)";
        else
          w << "rotated by " << std::setprecision(1) << a->frame_rotation * 180.0 / M_PI
            << " deg (headings " << a->yaw_offset * 180.0 / M_PI << " deg) from the first pose on, median offset ("
            << std::setprecision(2) << a->offset_x << ", " << a->offset_y << ") m, " << a->frame_residual
            << " m left after the rotation";
        w << ": a map in another frame than the tag survey, or a track held on a look-alike place from the start?";
        break;
      case eval::AgreementShape::kStep:
        w << "agreeing until " << std::setprecision(1) << a->onset_t - t0 << " s after the start, then off by ("
          << std::setprecision(2) << a->late_offset_x << ", " << a->late_offset_y << ") m, the same from there on (spread "
          << a->late_spread << " m): they parted once and stayed apart (a slip or a lift the track did not follow, or a look-alike place?)";
        break;
      default:
        w << "median offset (" << a->offset_x << ", " << a->offset_y << ") m, " << std::setprecision(1)
          << a->yaw_offset * 180.0 / M_PI << " deg, changing along the path (spread " << std::setprecision(2)
          << a->spread << " m";
        if (std::isfinite(a->onset_t)) w << "; agreeing until " << std::setprecision(1) << a->onset_t - t0 << " s after the start";
        w << "): is the track lost?";
    }
    warn(w.str());
  }
  if (!astray.empty()) {
    std::ostringstream w;
    for (std::size_t i = 0; i < astray.size(); ++i) w << (i ? " and " : "") << astray[i];
    w << " agree with each other but not with the RFID segment poses, which wander off them: "
         "the RFID tracker is astray, not the map-based tracks";
    warn(w.str());
  }
  return out;
}

}  // namespace

// The report's figures, independent of each other: drawn at once, their
// warnings told afterwards in their order.
void draw_figures(const RunOptions& o, const Trackers& trackers, const Inputs& in, const Recording& rec,
                  const core::AntennaMounts& mounts, const TagsStage& tag_stage, const fs::path& dir,
                  const std::function<void(const std::string&)>& warn) {
  constexpr std::size_t kFigures = 4;
  std::vector<std::vector<std::string>> figure_warnings(kFigures);
  core::run_tasks(kFigures, o.execution.threads, [&](std::size_t k) {
    const auto figure_warn = [&figure_warnings, k](const std::string& w) { figure_warnings[k].push_back(w); };
    // The longest first (its holographic map, itself on every thread).
    if (k == 0) draw_tag_figures(tag_stage, rec, mounts, dir, o.execution.threads, figure_warn);
    if (k == 1) draw_map(trackers, in, o.input.sensor_gap_s, dir);
    if (k == 2) draw_error_plot(trackers, in, o.input.sensor_gap_s, dir);
    if (k == 3) draw_error_cdf(o, tag_stage, dir);
  });
  for (const auto& ws : figure_warnings)
    for (const auto& w : ws) warn(w);
}

// What each stage cost, for the summary's "timing".
struct StageTimes {
  Clock::time_point start;
  double tags_s = 0.0, report_s = 0.0, tracking_peak_mb = 0.0;
};

Json timing_json(const StageTimes& t, const Trackers& trackers, const Recording& rec, const TagsStage& tag_stage) {
  const tracking::Tracker* lidar = trackers.find("lidar");
  Json timing;
  timing["total_s"] = seconds_since(t.start);
  timing["recording_s"] = number(std::isnan(rec.first_t) ? std::nullopt : std::optional<double>(rec.last_t - rec.first_t));
  timing["scans"] = rec.scans;
  timing["rfid_reads"] = rec.reads.size();
  timing["per_scan_ms"] = number(lidar && rec.scans ? std::optional<double>(1e3 * lidar->report().seconds / rec.scans) : std::nullopt);
  timing["per_segment_fit_ms"] = number(per_segment_fit_ms(trackers));
  timing["per_tag_ms"] = number(tag_stage.per_tag_ms);
  Json stages;
  stages["read_and_track_s"] = rec.seconds;
  for (const auto& tr : trackers.all) stages[tr->name() + "_s"] = tr->report().seconds;
  stages["tags_s"] = t.tags_s;
  stages["report_s"] = t.report_s;
  timing["stages"] = stages;
  if (!tag_stage.correction_timing.empty()) timing["trajectory_correction"] = tag_stage.correction_timing;
  Json memory;
  memory["peak_after_tracking_mb"] = t.tracking_peak_mb;
  memory["peak_mb"] = peak_rss_mb();
  timing["memory"] = memory;
  return timing;
}

// report.md: the tables of metrics.csv and summary.json, and the figures
// this run could draw.
void write_report_md(const RunOptions& o, const Scores& scores, const Json& tags, const Trackers& trackers,
                     const fs::path& dir) {
  write_file_atomically((dir / "report.md").string(), [&](std::ostream& out) {
    out << "# relock run\n\nRecording: `" << o.input.rawlog << "`\n\n## Trajectory errors\n\n```\n" << scores.metrics_csv
        << "```\n\n";
    // Only the pictures this run could draw (no map, no ground truth: fewer).
    for (const auto& [file, caption] : {std::pair<const char*, const char*>{"map_trajectories.png", "trajectories"},
                                        {"error_vs_distance.png", "error against distance"}})
      if (fs::exists(dir / "images" / file)) out << "![" << caption << "](images/" << file << ")\n\n";
    // Target tags from each trajectory: raw and corrected mean errors, and
    // the leave-one-out on the references (which needs no target truth).
    const auto cm = [](const Json& v) {
      std::ostringstream os;
      if (v.is_number()) os << std::fixed << std::setprecision(1) << 100.0 * v.get<double>() << " cm";
      else os << "–";
      return os.str();
    };
    if (!tags.empty()) {
      out << "## Target tags (" << o.tags.method << ", mean error)\n\n"
          << "| trajectory | located | raw | mean-corrected | local-corrected | references, leave-one-out raw / mean / local "
             "| refined trajectory | references held out, raw / refined |\n"
          << "|---|---|---|---|---|---|---|---|\n";
      for (const auto& [name, t] : tags.items()) {
        const Json& c = t["corrected"];
        out << "| " << name << " | " << t["n_located"].get<std::size_t>() << " / " << t["n_targets"].get<std::size_t>()
            << " | " << cm(t["mean_error_m"]) << " | " << (c.is_null() ? "–" : cm(c["mean"]["mean_error_m"])) << " | "
            << (c.is_null() ? "–" : cm(c["local"]["mean_error_m"])) << " | ";
        if (!c.is_null() && !c["leave_one_out"].is_null()) {
          const Json& l = c["leave_one_out"];
          out << l["n"].get<std::size_t>() << ": " << cm(l["raw_m"]) << " / " << cm(l["mean_m"]) << " / " << cm(l["local_m"]);
        } else {
          out << "–";
        }
        // The trajectory correction: its targets, whether they are the
        // configured correction's, and its honest score.
        const Json* tj = !c.is_null() && c.contains("trajectory") ? &c["trajectory"] : nullptr;
        out << " | ";
        if (tj && (*tj)["refined"].get<bool>())
          out << cm((*tj)["mean_error_m"]) << ((*tj)["used"].get<bool>() ? " (used)" : " (not used: local)");
        else
          out << (tj ? "not refined" : "–");
        out << " | ";
        if (tj && !(*tj)["held_out"].is_null()) {
          const Json& h = (*tj)["held_out"];
          out << h["n"].get<std::size_t>() << ": " << cm(h["raw_m"]) << " / " << cm(h["refined_m"]);
        } else {
          out << "–";
        }
        out << " |\n";
      }
      out << "\n";
    }
    if (fs::exists(dir / "images" / "tag_error_cdf.png"))
      out << "![target-tag errors, cumulative](images/tag_error_cdf.png)\n\n";
    for (const auto& tr : trackers.all)
      if (fs::exists(dir / "images" / ("tags_" + tr->name() + ".png")))
        out << "![tags from the " << tr->name() << " trajectory](images/tags_" << tr->name() << ".png)\n\n";
    // The phase curves and the holographic score, of the tags drawn.
    std::vector<std::string> figures;
    for (const auto& f : fs::directory_iterator(dir / "images")) {
      const std::string n = f.path().filename().string();
      if (n.rfind("holographic_", 0) == 0 || n.rfind("phase_", 0) == 0) figures.push_back(n);
    }
    std::sort(figures.begin(), figures.end());
    if (!figures.empty()) out << "## Phase of a few tags\n\n";
    for (const auto& n : figures) out << "![" << n.substr(0, n.size() - 4) << "](images/" << n << ")\n\n";
    out << "Figures: `summary.json`; effective configuration: `config.ini`.\n";
  });
}

void run(const RunOptions& o, const std::string& out_dir, const RunCallbacks& cb) {
  const auto t_start = Clock::now();
  const auto warn = [&](const std::string& w) {
    if (cb.warning) cb.warning(w);
  };
  // Refused before any work when it cannot be written; gone if the run fails.
  StagedFolder staged(out_dir, "summary.json");
  const fs::path tmp(staged.path());
  const Inputs in = read_inputs(o, warn);
  Trackers trackers = make_trackers(o, in, warn);
  const Recording rec = track(o, trackers, cb, warn);
  const double tracking_peak_mb = peak_rss_mb();
  const core::AntennaMounts& mounts = in.mounts.empty() ? rec.mounts : in.mounts;
  const rfid::EstimatorCounts* rc = trackers.rfid ? &trackers.rfid->counts() : trackers.fused ? trackers.fused->rfid_counts() : nullptr;
  if (rc && rc->reads_unknown_epc) warn(std::to_string(rc->reads_unknown_epc) + " reads of EPCs in no tag list (ignored)");

  fs::create_directories(tmp / "trajectories");
  fs::create_directories(tmp / "images");

  const Scores scores = score_trackers(trackers, in, rec, o.input.sensor_gap_s, tmp, warn);
  const auto t_tags = Clock::now();
  const TagsStage tag_stage = localize_tags(o, trackers, in, rec, mounts, tmp, cb, warn);
  const Json& tags = tag_stage.json;
  const double tags_s = seconds_since(t_tags);
  const auto t_report = Clock::now();
  throw_if_interrupted();
  if (cb.progress) cb.progress({"report", NAN, 0.0, ""});
  draw_figures(o, trackers, in, rec, mounts, tag_stage, tmp, warn);
  const double report_s = seconds_since(t_report);

  const Json timing = timing_json({t_start, tags_s, report_s, tracking_peak_mb}, trackers, rec, tag_stage);
  Json summary;
  summary["trackers"] = scores.trackers;
  summary["tags"] = tags;
  summary["timing"] = timing;
  summary["recording"] = recording_json(rec);
  summary["agreement"] = agreement_json(trackers, o.trackers.map_agreement_m, o.input.sensor_gap_s, rec.first_t, warn);
  write_file_atomically((tmp / "summary.json").string(), [&](std::ostream& out) { out << summary.dump(2) << "\n"; });
  write_file_atomically((tmp / "metrics.csv").string(), [&](std::ostream& out) { out << scores.metrics_csv; });
  o.save((tmp / "config.ini").string());
  write_report_md(o, scores, tags, trackers, tmp);
  throw_if_interrupted();
  staged.commit();
}

}  // namespace relock::pipeline
