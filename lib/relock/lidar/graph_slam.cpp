#include "relock/lidar/graph_slam.h"

#include <mrpt/graphs/CNetworkOfPoses.h>
#include <mrpt/graphslam/levmarq.h>
#include <mrpt/maps/COccupancyGridMap2D.h>
#include <mrpt/maps/CSimplePointsMap.h>
#include <mrpt/obs/CObservation2DRangeScan.h>
#include <mrpt/poses/CPosePDFGaussianInf.h>
#include <mrpt/slam/CICP.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "relock/core/error.h"
#include "relock/io/rawlog_reader.h"

namespace relock::lidar {
namespace {

core::Pose2D inverse(const core::Pose2D& p) { return core::relative({0, 0, 0}, p); }

mrpt::poses::CPose2D to_mrpt(const core::Pose2D& p) { return {p.x, p.y, p.yaw}; }
core::Pose2D from_mrpt(const mrpt::poses::CPose2D& p) { return {p.x(), p.y(), p.phi()}; }


Points2D transformed(const Points2D& points, const core::Pose2D& at) {
  const float c = static_cast<float>(std::cos(at.yaw)), s = static_cast<float>(std::sin(at.yaw));
  Points2D out;
  out.reserve(points.size());
  for (const auto& p : points)
    out.emplace_back(static_cast<float>(at.x) + c * p.x() - s * p.y(), static_cast<float>(at.y) + s * p.x() + c * p.y());
  return out;
}

mrpt::maps::CSimplePointsMap points_map(const Points2D& points) {
  mrpt::maps::CSimplePointsMap m;
  m.reserve(points.size());
  for (const auto& p : points) m.insertPointFast(p.x(), p.y(), 0);
  m.mark_as_modified();
  return m;
}

// The score of a point on the reference: exp(-d^2 / 2 sigma^2) of its
// distance to the nearest reference point (sigma = one cell), on a grid
// (the correlative scan matcher of Olson, ICRA 2009).
struct ScoreGrid {
  double x0 = 0, y0 = 0, cell = 0.1;
  int nx = 0, ny = 0;
  std::vector<float> v;

  ScoreGrid(const Points2D& ref, double cell_size, double xmin, double ymin, double xmax, double ymax) : cell(cell_size) {
    x0 = xmin, y0 = ymin;
    nx = static_cast<int>(std::ceil((xmax - xmin) / cell)) + 1;
    ny = static_cast<int>(std::ceil((ymax - ymin) / cell)) + 1;
    v.assign(static_cast<std::size_t>(nx) * ny, 0.0f);
    const int r = 2;
    for (const auto& p : ref) {
      const int cx = static_cast<int>(std::floor((p.x() - x0) / cell)), cy = static_cast<int>(std::floor((p.y() - y0) / cell));
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int ix = cx + dx, iy = cy + dy;
          if (ix < 0 || iy < 0 || ix >= nx || iy >= ny) continue;
          const double ex = x0 + (ix + 0.5) * cell - p.x(), ey = y0 + (iy + 0.5) * cell - p.y();
          const float sc = static_cast<float>(std::exp(-(ex * ex + ey * ey) / (2 * cell * cell)));
          float& c = v[static_cast<std::size_t>(iy) * nx + ix];
          c = std::max(c, sc);
        }
    }
  }
};

}  // namespace

Points2D scan_points(const mrpt::obs::CObservation2DRangeScan& scan, double spacing) {
  mrpt::maps::CSimplePointsMap m;
  m.insertionOptions.minDistBetweenLaserPoints = static_cast<float>(spacing);
  m.insertObservation(scan);
  Points2D out(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) {
    float x, y;
    m.getPoint(i, x, y);
    out[i] = {x, y};
  }
  return out;
}

namespace {

// Up to ~150 points of the scan, evenly along it, for the searches.
Points2D sparse_points(const Points2D& scan) {
  const std::size_t stride = std::max<std::size_t>(1, scan.size() / 150);
  Points2D sparse;
  for (std::size_t i = 0; i < scan.size(); i += stride) sparse.push_back(scan[i]);
  return sparse;
}

double reach_of(const Points2D& points) {
  double reach = 0;
  for (const auto& p : points) reach = std::max(reach, static_cast<double>(p.norm()));
  return reach;
}

// A grid over the reference points, clipped to `margin` m around `centre`.
std::optional<ScoreGrid> score_grid(const Points2D& reference, const core::Pose2D& centre, double margin, double cell) {
  double xmin = centre.x + margin, ymin = centre.y + margin, xmax = centre.x - margin, ymax = centre.y - margin;
  for (const auto& p : reference)
    xmin = std::min<double>(xmin, p.x()), ymin = std::min<double>(ymin, p.y()), xmax = std::max<double>(xmax, p.x()),
    ymax = std::max<double>(ymax, p.y());
  xmin = std::max(xmin, centre.x - margin), ymin = std::max(ymin, centre.y - margin);
  xmax = std::min(xmax, centre.x + margin), ymax = std::min(ymax, centre.y + margin);
  if (!(xmax > xmin && ymax > ymin)) return std::nullopt;
  return ScoreGrid(reference, cell, xmin, ymin, xmax, ymax);
}

struct SearchResult {
  core::Pose2D pose;
  double score = 0;      // mean point score of the best pose
  double ambiguity = 1;  // best score farther than `distinct` from the best / best
};

// Exhaustive search over a window of positions (the grid's cells) and
// headings: the best pose, and how well the best rival position scores.
SearchResult correlative_search(const ScoreGrid& grid, const Points2D& sparse, const core::Pose2D& guess, double window,
                                double yaw_window, double yaw_step, double distinct) {
  const int half = static_cast<int>(std::round(window / grid.cell));
  const int side = 2 * half + 1;
  const int yaw_half = static_cast<int>(std::round(yaw_window / yaw_step));
  std::vector<float> best_at(static_cast<std::size_t>(side) * side, 0.0f);
  SearchResult out;
  out.pose = guess;
  double best = -1;
  int best_a = 0, best_b = 0;
  std::vector<int> ix(sparse.size()), iy(sparse.size());
  for (int k = -yaw_half; k <= yaw_half; ++k) {
    const double yaw = guess.yaw + k * yaw_step, c = std::cos(yaw), s = std::sin(yaw);
    for (std::size_t i = 0; i < sparse.size(); ++i) {
      const double wx = guess.x + c * sparse[i].x() - s * sparse[i].y(), wy = guess.y + s * sparse[i].x() + c * sparse[i].y();
      ix[i] = static_cast<int>(std::floor((wx - grid.x0) / grid.cell));
      iy[i] = static_cast<int>(std::floor((wy - grid.y0) / grid.cell));
    }
    for (int b = -half; b <= half; ++b)
      for (int a = -half; a <= half; ++a) {
        float sum = 0;
        for (std::size_t i = 0; i < sparse.size(); ++i) {
          const int x = ix[i] + a, y = iy[i] + b;
          if (x >= 0 && y >= 0 && x < grid.nx && y < grid.ny) sum += grid.v[static_cast<std::size_t>(y) * grid.nx + x];
        }
        const float score = sum / static_cast<float>(sparse.size());
        float& cell = best_at[static_cast<std::size_t>(b + half) * side + (a + half)];
        cell = std::max(cell, score);
        if (score > best) {
          best = score, best_a = a, best_b = b;
          out.pose = {guess.x + a * grid.cell, guess.y + b * grid.cell, core::wrap_to_pi(yaw)};
        }
      }
  }
  out.score = best;
  double rival = 0;
  const double distinct_cells = distinct / grid.cell;
  for (int b = -half; b <= half; ++b)
    for (int a = -half; a <= half; ++a)
      if (std::hypot(a - best_a, b - best_b) > distinct_cells)
        rival = std::max<double>(rival, best_at[static_cast<std::size_t>(b + half) * side + (a + half)]);
  out.ambiguity = best > 0 ? rival / best : 1.0;
  return out;
}

}  // namespace

LoopCheck verify_loop_closure(const Points2D& reference, const Points2D& scan, const core::Pose2D& guess, double window,
                              const MapOptions& o) {
  LoopCheck out;
  if (reference.size() < 20 || scan.size() < 20) return out.why = "too few points", out;
  const Points2D sparse = sparse_points(scan);
  const auto grid = score_grid(reference, guess, window + reach_of(sparse) + 3 * o.loop_search_step, o.loop_search_step);
  if (!grid) return out.why = "reference out of reach", out;
  const SearchResult found =
      correlative_search(*grid, sparse, guess, window, o.loop_search_yaw, o.loop_search_yaw_step, o.loop_distinct);
  const core::Pose2D best_pose = found.pose;
  const double best = found.score;
  out.score = best;
  out.ambiguity = found.ambiguity;
  if (best < o.loop_min_score) return out.why = "score", out;
  if (out.ambiguity > o.loop_max_ambiguity) return out.why = "ambiguous", out;

  // ICP from the best cell, then the share of points that lie on the reference.
  mrpt::maps::CSimplePointsMap ref = points_map(reference), query = points_map(scan);
  mrpt::slam::CICP icp;
  icp.options.maxIterations = 60;
  icp.options.thresholdDist = static_cast<float>(2 * o.loop_search_step);
  icp.options.thresholdAng = static_cast<float>(o.loop_search_yaw_step);
  icp.options.ALFA = 0.5f;
  icp.options.smallestThresholdDist = 0.05f;
  icp.options.onlyUniqueRobust = false;
  mrpt::slam::CICP::TReturnInfo info;
  const auto pdf = icp.Align(&ref, &query, to_mrpt(best_pose), info);
  out.pose = from_mrpt(pdf->getMeanVal());
  const double c = std::cos(out.pose.yaw), s = std::sin(out.pose.yaw);
  const float max_sq = static_cast<float>(o.loop_match_distance * o.loop_match_distance);
  std::size_t near = 0;
  for (const auto& p : scan) {
    const float d2 = ref.kdTreeClosestPoint2DsqrError(static_cast<float>(out.pose.x + c * p.x() - s * p.y()),
                                                      static_cast<float>(out.pose.y + s * p.x() + c * p.y()));
    near += d2 <= max_sq;
  }
  out.goodness = static_cast<double>(near) / scan.size();
  if (out.goodness < o.loop_min_goodness) return out.why = "goodness", out;
  // ICP may not wander off the searched optimum: it refines it.
  if (std::hypot(out.pose.x - best_pose.x, out.pose.y - best_pose.y) > 2 * o.loop_search_step ||
      std::abs(core::wrap_to_pi(out.pose.yaw - best_pose.yaw)) > 2 * o.loop_search_yaw_step)
    return out.why = "icp moved", out;
  out.accepted = true;
  return out;
}

namespace {

struct Keyframe {
  core::Pose2D pose;    // current estimate
  Points2D points;      // robot frame
  std::shared_ptr<mrpt::obs::CObservation2DRangeScan> scan;
  double path = 0;      // m travelled to here
};

struct Edge {
  std::size_t from, to;
  core::Pose2D z;       // pose of `to` in the frame of `from`
  double std_xy, std_yaw;
};

double chi2(const Edge& e, const std::vector<Keyframe>& kf) {
  const core::Pose2D r = core::relative(core::relative(kf[e.to].pose, kf[e.from].pose), e.z);
  return (r.x * r.x + r.y * r.y) / (e.std_xy * e.std_xy) + r.yaw * r.yaw / (e.std_yaw * e.std_yaw);
}

void optimize(std::vector<Keyframe>& kf, const std::vector<Edge>& edges, unsigned iterations) {
  mrpt::graphs::CNetworkOfPoses2DInf graph;
  graph.root = 0;
  for (std::size_t i = 0; i < kf.size(); ++i) graph.nodes[i] = to_mrpt(kf[i].pose);
  for (const auto& e : edges) {
    mrpt::poses::CPosePDFGaussianInf z;
    z.mean = to_mrpt(e.z);
    z.cov_inv.setZero();
    z.cov_inv(0, 0) = z.cov_inv(1, 1) = 1.0 / (e.std_xy * e.std_xy);
    z.cov_inv(2, 2) = 1.0 / (e.std_yaw * e.std_yaw);
    graph.insertEdge(e.from, e.to, z);
  }
  mrpt::graphslam::TResultInfoSpaLevMarq info;
  mrpt::containers::yaml params;
  params["max_iterations"] = static_cast<uint64_t>(iterations);
  mrpt::graphslam::optimize_graph_spa_levmarq(graph, info, nullptr, params);
  for (std::size_t i = 0; i < kf.size(); ++i) kf[i].pose = from_mrpt(graph.nodes.at(i));
}

}  // namespace

IcpSlamResult build_map_graph_slam(const std::string& rawlog, const MapOptions& o,
                                   const std::function<void(double)>& progress) {
  mrpt::slam::CICP icp;  // the front end's, as relock map's ICP-SLAM matches
  icp.options.maxIterations = 80;
  icp.options.minAbsStep_trans = 1e-6f;
  icp.options.minAbsStep_rot = 1e-6f;
  icp.options.thresholdDist = 0.3f;
  icp.options.thresholdAng = static_cast<float>(5 * M_PI / 180);
  icp.options.ALFA = 0.8f;
  icp.options.smallestThresholdDist = 0.05f;
  icp.options.onlyUniqueRobust = true;
  icp.options.corresponding_points_decimation = 5;

  std::vector<Keyframe> kf;
  std::vector<Edge> edges;           // sequential edges, then closures
  std::vector<std::size_t> closures; // indices into edges
  struct ScanPose {
    double t;
    std::size_t keyframe;
    core::Pose2D offset;             // from the keyframe
  };
  std::vector<ScanPose> scans;
  struct Pending {
    std::size_t k;                   // keyframe
    Edge edge;
    core::Pose2D correction;         // closure pose (+) inverse(estimate)
  };
  std::vector<Pending> pending;
  mrpt::maps::CSimplePointsMap local;
  std::optional<ScoreGrid> local_grid;  // the same points, for the correlative search
  const auto rebuild_local = [&] {
    local.clear();
    const std::size_t first = kf.size() > o.local_keyframes ? kf.size() - o.local_keyframes : 0;
    Points2D world;
    for (std::size_t i = first; i < kf.size(); ++i) {
      for (const auto& p : transformed(kf[i].points, kf[i].pose)) local.insertPointFast(p.x(), p.y(), 0), world.push_back(p);
    }
    local.mark_as_modified();
    local_grid = score_grid(world, kf.back().pose, o.max_range + 2 * o.scan_search_xy, o.loop_search_step);
  };
  double path_at_last_closure = 0;
  std::size_t rejected = 0;

  core::Pose2D current{0, 0, 0}, skipped{0, 0, 0};
  double path = 0;
  for_each_scan(rawlog, o.max_range, [&](double t, const auto& scan, const std::optional<core::Pose2D>& motion) {
    if (!scans.empty() && !(t > scans.back().t)) {  // one pose per stamp; its motion goes to the next scan
      skipped = core::compose(skipped, motion.value_or(core::Pose2D{0, 0, 0}));
      return;
    }
    const core::Pose2D inc = core::compose(skipped, motion.value_or(core::Pose2D{0, 0, 0}));
    skipped = {0, 0, 0};
    Points2D points = scan_points(*scan, o.point_spacing);
    const core::Pose2D before = current;
    current = core::compose(current, inc);
    if (!kf.empty() && points.size() >= 10 && local.size() >= 10) {
      // ICP from the odometry's guess and, when it differs, from the best
      // pose of a correlative search around it: in a fast turn (20 deg
      // between two scans) the odometry's heading can be off by more than
      // ICP's reach.
      std::vector<core::Pose2D> starts{current};
      if (local_grid) {
        const SearchResult sr = correlative_search(*local_grid, sparse_points(points), current, o.scan_search_xy,
                                                   o.scan_search_yaw, o.loop_search_yaw_step, o.loop_distinct);
        const core::Pose2D d = core::relative(sr.pose, current);
        if (std::hypot(d.x, d.y) > o.loop_search_step || std::abs(d.yaw) > o.loop_search_yaw_step) starts.push_back(sr.pose);
      }
      const auto query = points_map(points);
      double best = -1;
      core::Pose2D matched = current;
      for (const auto& start : starts) {
        mrpt::slam::CICP::TReturnInfo info;
        const auto pdf = icp.Align(&local, &query, to_mrpt(start), info);
        if (info.goodness > best) best = info.goodness, matched = from_mrpt(pdf->getMeanVal());
      }
      if (best >= o.scan_min_goodness) current = matched;
    }
    path += std::hypot(current.x - before.x, current.y - before.y);

    const bool first = kf.empty();
    const core::Pose2D from_last = first ? core::Pose2D{} : core::relative(current, kf.back().pose);
    if (first || std::hypot(from_last.x, from_last.y) >= o.keyframe_distance || std::abs(from_last.yaw) >= o.keyframe_angle) {
      kf.push_back({current, std::move(points), scan, path});
      const std::size_t k = kf.size() - 1;
      if (k > 0) edges.push_back({k - 1, k, from_last, o.edge_std_xy, o.edge_std_yaw});

      // Loop closure: candidates near in the estimate, far along the path.
      const double window =
          std::min(o.loop_search_xy, o.loop_min_window + o.loop_window_growth * (path - path_at_last_closure));
      std::vector<std::size_t> candidates;
      for (std::size_t j = 0; j < k; ++j)
        if (path - kf[j].path > o.loop_min_path &&
            std::hypot(kf[j].pose.x - current.x, kf[j].pose.y - current.y) < o.loop_radius)
          candidates.push_back(j);
      std::sort(candidates.begin(), candidates.end(), [&](std::size_t a, std::size_t b) {
        return std::hypot(kf[a].pose.x - current.x, kf[a].pose.y - current.y) <
               std::hypot(kf[b].pose.x - current.x, kf[b].pose.y - current.y);
      });
      // At most two tries per keyframe (the cost of a search), on two
      // different passes of the old path: the nearest keyframe of each
      // stretch (5 m apart along the path) stands for its neighbours, whose
      // points its submap holds anyway.
      constexpr std::size_t kMaxTries = 2;
      constexpr double kStretch = 5.0;
      std::vector<std::size_t> tried;
      bool accepted = false;
      for (const std::size_t j : candidates) {
        if (tried.size() == kMaxTries || accepted) break;
        if (std::any_of(tried.begin(), tried.end(), [&](std::size_t t) { return std::abs(kf[t].path - kf[j].path) < kStretch; }))
          continue;
        tried.push_back(j);
        Points2D reference;
        const std::size_t lo = j > o.loop_submap_keyframes ? j - o.loop_submap_keyframes : 0;
        for (std::size_t i = lo; i <= j + o.loop_submap_keyframes && i < k; ++i) {
          if (path - kf[i].path <= o.loop_min_path) continue;
          for (const auto& p : transformed(kf[i].points, kf[i].pose)) reference.push_back(p);
        }
        const LoopCheck check = verify_loop_closure(reference, kf[k].points, current, window, o);
        if (!check.accepted) {
          ++rejected;
          continue;
        }
        const Edge closure{j, k, core::relative(check.pose, kf[j].pose), o.loop_std_xy, o.loop_std_yaw};
        const core::Pose2D moved = core::relative(check.pose, current);
        const core::Pose2D correction = core::compose(check.pose, inverse(current));
        std::vector<Edge> take;
        if (std::hypot(moved.x, moved.y) <= o.loop_agree_xy && std::abs(moved.yaw) <= o.loop_agree_yaw) {
          take.push_back(closure);
        } else {
          // A large correction needs a second closure, a little later, agreeing with it.
          for (const auto& p : pending) {
            if (k - p.k > o.loop_confirm_window) continue;
            const core::Pose2D d = core::relative(check.pose, core::compose(p.correction, current));
            if (std::hypot(d.x, d.y) <= o.loop_agree_xy && std::abs(d.yaw) <= o.loop_agree_yaw) {
              take = {p.edge, closure};
              break;
            }
          }
          if (take.empty()) pending.push_back({k, closure, correction});
        }
        if (take.empty()) continue;
        accepted = true;
        for (const auto& e : take) closures.push_back(edges.size()), edges.push_back(e);
        pending.clear();
        const core::Pose2D last_old = kf.back().pose;
        optimize(kf, edges, o.optimizer_iterations);
        // A closure the optimised graph does not agree with is dropped.
        const std::size_t before_check = closures.size();
        for (std::size_t c = closures.size(); c-- > 0;)
          if (chi2(edges[closures[c]], kf) > o.loop_max_chi2) {
            edges.erase(edges.begin() + static_cast<std::ptrdiff_t>(closures[c]));
            for (std::size_t d = c + 1; d < closures.size(); ++d) --closures[d];
            closures.erase(closures.begin() + static_cast<std::ptrdiff_t>(c));
          }
        if (closures.size() != before_check) {
          rejected += before_check - closures.size();
          optimize(kf, edges, o.optimizer_iterations);
        }
        path_at_last_closure = path;
        current = core::compose(kf.back().pose, core::relative(current, last_old));
      }
      pending.erase(std::remove_if(pending.begin(), pending.end(), [&](const Pending& p) { return k - p.k > o.loop_confirm_window; }),
                    pending.end());
      rebuild_local();
    }
    scans.push_back({t, kf.size() - 1, core::relative(current, kf.back().pose)});
  }, progress);

  IcpSlamResult out;
  for (const auto& s : scans) out.path.push_back({s.t, core::compose(kf[s.keyframe].pose, s.offset)});
  out.keyframes = kf.size();
  out.loop_closures = closures.size();
  out.loop_rejected = rejected;
  out.grid = std::make_shared<mrpt::maps::COccupancyGridMap2D>(-1.0f, 1.0f, -1.0f, 1.0f, static_cast<float>(o.resolution));
  out.grid->insertionOptions.maxDistanceInsertion = static_cast<float>(o.max_range);
  for (const auto& k : kf) out.grid->insertObservation(*k.scan, mrpt::poses::CPose3D(k.pose.x, k.pose.y, 0, k.pose.yaw, 0, 0));
  if (progress) progress(1.0);
  return out;
}

}  // namespace relock::lidar
