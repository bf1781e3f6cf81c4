#include "relock/pipeline/run.h"

#include <mrpt/maps/COccupancyGridMap2D.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "relock/core/error.h"
#include "relock/core/files.h"
#include "relock/correction/drift_correction.h"
#include "relock/eval/statistics.h"
#include "relock/eval/trajectory_metrics.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/map_loader.h"
#include "relock/io/rawlog_info.h"
#include "relock/io/rawlog_reader.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"
#include "relock/report/line_plot.h"
#include "relock/report/map_canvas.h"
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
    auto loaded = io::load_occupancy_grid(o.input.map, io::ImageMapOptions{});
    for (const auto& w : loaded.warnings) warn(w);
    in.grid = loaded.grid;
  }
  if (!o.input.tags.empty()) in.tags = io::read_tags_csv(o.input.tags);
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
  std::size_t scans = 0;
  double first_t = NAN, last_t = NAN;
  double seconds = 0.0;
};

Recording track(const RunOptions& o, Trackers& trackers, const RunCallbacks& cb,
                const std::function<void(const std::string&)>& warn) {
  const auto t0 = Clock::now();
  Recording rec;
  io::RawlogReader reader(o.input.rawlog);
  const double size = static_cast<double>(fs::file_size(o.input.rawlog));
  io::RawlogEvent ev;
  std::size_t n = 0;
  while (reader.next(ev)) {
    const double t = io::event_time(ev);
    if (std::isnan(rec.first_t)) rec.first_t = t;
    rec.last_t = t;
    if (std::holds_alternative<io::ScanEvent>(ev)) ++rec.scans;
    if (const auto* r = std::get_if<io::RfidEvent>(&ev)) {
      rec.reads.insert(rec.reads.end(), r->reads.begin(), r->reads.end());
      if (rec.mounts.empty()) rec.mounts = r->antennas;
    }
    for (auto& tr : trackers.all) tr->process(ev);
    // The reader's position in the file is not exposed; ~60 bytes per event is typical.
    if (cb.progress && ++n % 200 == 0) cb.progress(std::min(1.0, static_cast<double>(n) / (size / 60.0 + 1)));
  }
  for (auto& tr : trackers.all) tr->finish();
  if (cb.progress) cb.progress(1.0);
  if (reader.stats().time_regressions)
    warn(std::to_string(reader.stats().time_regressions) + " events older than the previous one of their sensor");
  rec.seconds = seconds_since(t0);
  return rec;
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
  j["global_start"] = t.global_start() ? segments_json(*t.global_start()) : Json(nullptr);
  return j;
}

// Trajectories written, errors against the truth: summary "trackers" and metrics.csv.
struct Scores {
  Json trackers = Json::object();
  std::string metrics_csv;
};

Scores score_trackers(const Trackers& trackers, const Inputs& in, const fs::path& dir,
                      const std::function<void(const std::string&)>& warn) {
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
    if (in.truth) e = eval::trajectory_errors(tr->trajectory(), *in.truth);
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
    if (trackers.rfid == tr) j["segments"] = segments_json(trackers.rfid->counts());
    if (trackers.isar == tr) j["isar"] = isar_json(*trackers.isar);
    if (trackers.fused == tr) {
      const auto& f = *trackers.fused->fusion_counts();
      Json poses;
      poses["used"] = f.used;
      poses["down_weighted"] = f.down_weighted;
      poses["rejected_gate"] = f.rejected_gate;
      poses["injected"] = f.injected;
      poses["seeded_from_rfid"] = f.seeded_from_rfid;
      j["rfid_poses"] = poses;
      j["segments"] = segments_json(*trackers.fused->rfid_counts());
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

// One trajectory's tags on the map: true positions, estimates with an
// error line from the truth, and the corrected estimates.
void draw_tags(const std::shared_ptr<mrpt::maps::COccupancyGridMap2D>& grid, const tracking::Tracker& tr,
               const std::vector<rfid::TagResult>& results, const std::optional<correction::CorrectionResult>& corr,
               const std::string& method, const fs::path& file) {
  if (!grid) return;
  report::MapCanvas canvas(*grid);
  canvas.title("relock run: tags from the " + tr.name() + " trajectory, before and after " + method + " correction");
  canvas.path(tr.trajectory(), tracker_color(tr.name()), 1);
  const report::Color ref{200, 30, 30}, target{30, 150, 60}, est{20, 20, 20}, corrected{230, 120, 0}, err{220, 0, 0};
  const auto& fixed = corr ? (method == "mean" ? corr->mean_corrected : corr->local_corrected)
                           : std::map<std::string, Eigen::Vector3d>{};
  for (const auto& r : results) {
    if (r.tag.has_xy()) canvas.marker(*r.tag.x, *r.tag.y, r.tag.role == core::TagRole::kReference ? ref : target,
                                      r.tag.role == core::TagRole::kReference);
    if (r.estimate.status == rfid::TagStatus::kNotLocated || r.tag.role != core::TagRole::kTarget) continue;
    const Eigen::Vector3d& p = r.estimate.position;
    if (r.tag.has_xy()) canvas.line(*r.tag.x, *r.tag.y, p.x(), p.y(), err);
    canvas.disc(p.x(), p.y(), 0.02, est);
    if (const auto it = fixed.find(r.tag.epc); it != fixed.end()) canvas.disc(it->second.x(), it->second.y(), 0.02, corrected);
  }
  canvas.legend({{tr.name() + " trajectory", tracker_color(tr.name())},
                 {"reference tag", ref},
                 {"target tag (true)", target},
                 {"target estimate", est},
                 {"after " + method + " correction", corrected},
                 {"error (true to estimate)", err}});
  canvas.save_png(file.string());
}

// Tags localized from each trajectory: tags_<tracker>.csv and the summary's "tags".
Json localize_tags(const RunOptions& o, const Trackers& trackers, const Inputs& in, const Recording& rec,
                   const core::AntennaMounts& mounts, const fs::path& dir, double& per_tag_ms,
                   const std::function<void(const std::string&)>& warn) {
  Json tags_json = Json::object();
  if (rec.reads.empty() || !in.tags) return tags_json;
  if (mounts.empty()) {
    warn("no antenna mounts (rawlog or [input] antennas): tags not localized");
    return tags_json;
  }
  rfid::TagLocalizationOptions to;
  to.method = rfid::parse_tag_method(o.tags.method);
  for (const auto& tr : trackers.all) {
    if (tr->trajectory().size() < 2) continue;
    const auto results = rfid::locate_tags(rec.reads, tr->trajectory(), mounts, *in.tags, to);
    // The summary's errors are those of the table, so the two always agree.
    auto rows = rfid::result_rows(results);
    const auto corr = correction::correct_drift(results, tr->trajectory(), o.correction);
    const auto corrected_error = [&](const std::map<std::string, Eigen::Vector3d>& c, const rfid::TagResult& r) {
      const auto it = c.find(r.tag.epc);
      return it == c.end() ? std::optional<double>() : rfid::position_error(r.tag, it->second);
    };
    if (corr)
      for (std::size_t i = 0; i < rows.size(); ++i)
        if (results[i].tag.role == core::TagRole::kTarget)
          rows[i].error_corrected =
              corrected_error(o.correction.method == "mean" ? corr->mean_corrected : corr->local_corrected, results[i]);
    io::write_tag_results((dir / ("tags_" + tr->name() + ".csv")).string(), rows);
    draw_tags(in.grid, *tr, results, corr, o.correction.method, dir / "images" / ("tags_" + tr->name() + ".png"));
    // Target errors of the located targets: raw, and after each correction.
    std::vector<double> err, err_mean, err_local;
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
    }
    if (!results.empty()) per_tag_ms = 1e3 * secs / results.size();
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
      stats(o.correction.method == "mean" ? err_mean : err_local, c);
      stats(err_mean, by_mean);
      stats(err_local, by_local);
      c["n_references"] = corr->references.size();
      c["mean_reference_error_m"] = {corr->mean_error.x(), corr->mean_error.y(), corr->mean_error.z()};
      c["mean"] = by_mean;
      c["local"] = by_local;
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
  }
  return tags_json;
}

void draw_map(const Trackers& trackers, const Inputs& in, const fs::path& dir) {
  if (!in.grid) return;
  report::MapCanvas canvas(*in.grid);
  canvas.title("relock run: trajectories");
  std::vector<std::pair<std::string, report::Color>> legend;
  if (in.truth) {
    canvas.path(*in.truth, {0, 0, 0}, 3);
    legend.push_back({"ground truth", {0, 0, 0}});
  }
  for (const char* name : kTrackerOrder) {
    const tracking::Tracker* tr = trackers.find(name);
    if (!tr) continue;
    if (tr->trajectory().size() > 1) canvas.path(tr->trajectory(), tracker_color(name), 2);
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

// Position error against travelled distance, one line per tracker.
void draw_error_plot(const Trackers& trackers, const Inputs& in, const fs::path& dir) {
  if (!in.truth) return;
  std::vector<report::Series> series;
  std::vector<double> p95;
  double worst = 0;
  for (const char* name : kTrackerOrder) {
    const tracking::Tracker* tr = trackers.find(name);
    if (!tr || tr->trajectory().empty()) continue;
    report::Series s{name, tracker_color(name), eval::error_along_path(tr->trajectory(), *in.truth)};
    if (s.points.empty()) continue;
    std::vector<double> e;
    for (const auto& pt : s.points) e.push_back(pt.second), worst = std::max(worst, pt.second);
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

}  // namespace

void run(const RunOptions& o, const std::string& out_dir, const RunCallbacks& cb) {
  const auto t_start = Clock::now();
  const auto warn = [&](const std::string& w) {
    if (cb.warning) cb.warning(w);
  };
  const Inputs in = read_inputs(o, warn);
  Trackers trackers = make_trackers(o, in, warn);
  const Recording rec = track(o, trackers, cb, warn);
  const core::AntennaMounts& mounts = in.mounts.empty() ? rec.mounts : in.mounts;
  const rfid::EstimatorCounts* rc = trackers.rfid ? &trackers.rfid->counts() : trackers.fused ? trackers.fused->rfid_counts() : nullptr;
  if (rc && rc->reads_unknown_epc) warn(std::to_string(rc->reads_unknown_epc) + " reads of EPCs in no tag list (ignored)");

  // Write into a fresh folder beside the target, then move it into place.
  const fs::path final_dir(out_dir), tmp = final_dir.string() + ".tmp";
  fs::remove_all(tmp);
  fs::create_directories(tmp / "trajectories");
  fs::create_directories(tmp / "images");

  const Scores scores = score_trackers(trackers, in, tmp, warn);
  const auto t_tags = Clock::now();
  double per_tag_ms = NAN;
  const Json tags = localize_tags(o, trackers, in, rec, mounts, tmp, per_tag_ms, warn);
  const double tags_s = seconds_since(t_tags);
  const auto t_report = Clock::now();
  draw_map(trackers, in, tmp);
  draw_error_plot(trackers, in, tmp);
  const double report_s = seconds_since(t_report);

  const tracking::Tracker* lidar = trackers.find("lidar");
  Json timing;
  timing["total_s"] = seconds_since(t_start);
  timing["recording_s"] = number(std::isnan(rec.first_t) ? std::nullopt : std::optional<double>(rec.last_t - rec.first_t));
  timing["scans"] = rec.scans;
  timing["rfid_reads"] = rec.reads.size();
  timing["per_scan_ms"] = number(lidar && rec.scans ? std::optional<double>(1e3 * lidar->report().seconds / rec.scans) : std::nullopt);
  timing["per_segment_fit_ms"] = number(per_segment_fit_ms(trackers));
  timing["per_tag_ms"] = number(per_tag_ms);
  Json stages;
  stages["read_and_track_s"] = rec.seconds;
  for (const auto& tr : trackers.all) stages[tr->name() + "_s"] = tr->report().seconds;
  stages["tags_s"] = tags_s;
  stages["report_s"] = report_s;
  timing["stages"] = stages;
  Json summary;
  summary["trackers"] = scores.trackers;
  summary["tags"] = tags;
  summary["timing"] = timing;
  write_file_atomically((tmp / "summary.json").string(), [&](std::ostream& out) { out << summary.dump(2) << "\n"; });
  write_file_atomically((tmp / "metrics.csv").string(), [&](std::ostream& out) { out << scores.metrics_csv; });
  o.save((tmp / "config.ini").string());
  write_file_atomically((tmp / "report.md").string(), [&](std::ostream& out) {
    out << "# relock run\n\nRecording: `" << o.input.rawlog << "`\n\n## Trajectory errors\n\n```\n" << scores.metrics_csv
        << "```\n\n";
    // Only the pictures this run could draw (no map, no ground truth: fewer).
    for (const auto& [file, caption] : {std::pair<const char*, const char*>{"map_trajectories.png", "trajectories"},
                                        {"error_vs_distance.png", "error against distance"}})
      if (fs::exists(tmp / "images" / file)) out << "![" << caption << "](images/" << file << ")\n\n";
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
          << "| trajectory | located | raw | mean-corrected | local-corrected | references, leave-one-out raw / mean / local |\n"
          << "|---|---|---|---|---|---|\n";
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
        out << " |\n";
      }
      out << "\n";
    }
    for (const auto& tr : trackers.all)
      if (fs::exists(tmp / "images" / ("tags_" + tr->name() + ".png")))
        out << "![tags from the " << tr->name() << " trajectory](images/tags_" << tr->name() << ".png)\n\n";
    out << "Figures: `summary.json`; effective configuration: `config.ini`.\n";
  });
  fs::remove_all(final_dir);
  fs::rename(tmp, final_dir);
}

}  // namespace relock::pipeline
