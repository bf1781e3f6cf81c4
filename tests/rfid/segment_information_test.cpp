// Known-answer tests of the segment acceptance rule ([segment]
// min_information): the information a segment's own reads carry on its
// pose depends on the links read and their aperture, not on how many reads
// the reader's rate and the robot's speed put into the segment.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include "relock/rfid/phase_model.h"
#include "relock/rfid/pose_fit.h"
#include "relock/rfid/segment_pose_estimator.h"

namespace relock::rfid {
namespace {

const double kWavenumber = 4.0 * M_PI / wavelength(866.9e6);
constexpr double kLength = 0.16;  // m of travel: a segment ([segment] length_m ~ 0.15)
// [segment] min_information's physical bar: a direction known as well as
// the odometry relays it across the window.
constexpr double kBar = 1.0;

struct Link {
  double side;          // antenna's offset to the left of the robot, m
  Eigen::Vector3d tag;  // anchor frame: the robot ends the segment at the origin, heading +x
};

// Every link read every `spacing` m of the segment's travel (a rate over a
// speed: 1 cm is 30 reads/s at 0.3 m/s), the reads evenly spread (each
// stands for `spacing` of the path), one piece per link, all moving.
std::vector<PoseFitRead> segment_reads(const std::vector<Link>& links, double spacing, std::size_t& pieces) {
  std::vector<PoseFitRead> out;
  pieces = 0;
  const int n = static_cast<int>(std::lround(kLength / spacing));
  for (const auto& l : links) {
    for (int k = 0; k < n; ++k) {
      PoseFitRead r;
      r.antenna = {-kLength + (k + 0.5) * spacing, l.side};
      r.antenna_z = 0.8;
      r.tag = l.tag;
      r.wavenumber = kWavenumber;
      r.piece = static_cast<int>(pieces);
      out.push_back(r);
    }
    ++pieces;
  }
  return out;
}

// The estimator's measure on a path heading +x (the anchor's frame);
// `offset_variance`: each piece's offset prior (none: the piece is the
// segment's own).
double measure(const std::vector<PoseFitRead>& r, std::size_t pieces, const std::vector<double>* offset_variance = nullptr,
               double correlation_m = SegmentOptions{}.fit.read_correlation_m) {
  const SegmentOptions so;
  const WindowOptions wo;
  const Eigen::Matrix3d info = moving_information(r, pieces, {0, 0, 0}, wo.phase_std, correlation_m, offset_variance);
  return information_over_odometry(info, std::max(wo.length_m, so.length_m), 0.0, so);
}

double rule(const std::vector<Link>& links, double spacing, std::size_t* reads = nullptr,
            double correlation_m = SegmentOptions{}.fit.read_correlation_m) {
  std::size_t pieces = 0;
  const auto r = segment_reads(links, spacing, pieces);
  if (reads) *reads = r.size();
  return measure(r, pieces, nullptr, correlation_m);
}

// corridor_long's geometry: walls 1.1 m to either side, an antenna on each
// side 0.2 m off the centre, a reference on each wall ahead and behind.
const std::vector<Link> kCorridor{{0.2, {0.6, 1.1, 0.8}}, {-0.2, {-0.9, -1.1, 0.8}}};

TEST(SegmentInformation, AQuarterOfTheReadRateOrTwiceTheSpeedCarriesTheSameInformation) {
  std::size_t dense_reads = 0, sparse_reads = 0, fast_reads = 0;
  const double dense = rule(kCorridor, 0.01, &dense_reads);
  const double sparse = rule(kCorridor, 0.04, &sparse_reads);  // a quarter of the read rate
  const double fast = rule(kCorridor, 0.02, &fast_reads);      // twice the speed
  std::printf("information over the odometry's: every 1 cm %.2f, 4 cm %.2f, 2 cm %.2f\n", dense, sparse, fast);
  // The count the old rule ([segment] min_reads = 20) asked for is missed
  // at both, though the path is read at least once per correlation length.
  EXPECT_GE(dense_reads, 20u);
  EXPECT_LT(sparse_reads, 20u);
  EXPECT_LT(fast_reads, 20u);
  EXPECT_GE(dense, kBar);
  EXPECT_GE(sparse, kBar);
  EXPECT_GE(fast, kBar);
  // Known answer: with the range's gradient linear along the piece, its
  // information is (independent reads) x (the spread of the sampled
  // positions), and n reads every h spread as (L^2 - h^2) / 12: a quarter
  // of the rate keeps 94 % of it, twice the speed 99 %. The gradient's
  // curvature over the segment, (L / 1.1 m)^2 ~ 2 % of it, errs by the
  // same (h / L)^2 fraction: 0.2 % at most.
  const auto spread = [](double h) { return kLength * kLength - h * h; };
  EXPECT_NEAR(sparse / dense, spread(0.04) / spread(0.01), 0.002);
  EXPECT_NEAR(fast / dense, spread(0.02) / spread(0.01), 0.002);
}

TEST(SegmentInformation, ReadsDenserThanTheCorrelationLengthAddNothing) {
  // Reads every 2.5 mm or every cm: multipath errs alike within 5 cm, so
  // four times the reads are not four times the information.
  const double dense = rule(kCorridor, 0.01);
  const double denser = rule(kCorridor, 0.0025);
  const auto spread = [](double h) { return kLength * kLength - h * h; };
  EXPECT_NEAR(denser / dense, spread(0.0025) / spread(0.01), 0.002);
}

TEST(SegmentInformation, ManyReadsOfOneTagAheadAreRefused) {
  // One antenna, one tag 4 m ahead of it, read every 2.5 mm: 64 reads, more
  // than the old count asked, but the direction to the tag turns by a
  // degree over the segment: its range grows as the odometry says, and
  // once its offset is taken nothing of the pose is left.
  std::size_t reads = 0;
  const double ahead = rule({{0.2, {4.0, 0.3, 0.8}}}, 0.0025, &reads);
  EXPECT_GE(reads, 20u);
  EXPECT_LT(ahead, kBar);
  // The same tag abeam (3 m to the side) is accepted: its range changes
  // with the heading along the segment's travel (a lever of 0.16 m),
  // a direction the odometry knows poorly (6 deg over the window).
  EXPECT_GE(rule({{0.2, {-0.08, 3.2, 0.8}}}, 0.0025), kBar);
  // And a link read once in the segment has nothing of its own: its one
  // read goes to its phase offset.
  EXPECT_EQ(rule(kCorridor, kLength), 0.0);
}

// The window's reads of a piece along the segment's line, every `spacing`
// m from `near` to `near + span` m behind the anchor, of a tag at `tag`
// (the anchor at the origin heading +x, the antenna `side` m to the left).
WindowPiece window_piece(const Link& l, double near, double span, double spacing) {
  WindowPiece w;
  w.reads = static_cast<std::size_t>(std::lround(span / spacing)) + 1;
  w.near_m = near;
  w.span_m = span;
  const Eigen::Vector3d u = Eigen::Vector3d(-near, l.side, 0.8) - l.tag;
  w.radial2 = u.head<2>().squaredNorm() / u.squaredNorm();
  w.lateral2 = u.y() * u.y() / u.squaredNorm();
  w.wavenumber = kWavenumber;
  return w;
}

TEST(SegmentInformation, APieceTheWindowReadBeforeHasItsOffsetKnownAsTheOdometryRelaysIt) {
  // The tag 4 m ahead again, read every 4 cm, but its piece began 1 m
  // back, where the window placed its reads. Their offset reaches the
  // segment only as well as the odometry relays the antenna's position
  // over the lever (a random walk of 2 cm/sqrt(m): the mean of the reads'
  // levers 0.2-1.16 m weighs 0.2 + 0.96 / 3 m, 1.4 cm, 0.52 rad of phase at
  // k = 36 rad/m), not exactly: the range then measures the pose along the
  // line to the tag (and the heading, by the antenna's 0.2 m lever) a few
  // times as well as the odometry relays it across the window (1 m against
  // 0.52 m of walk), not the ~150 times a pinned offset claimed.
  const Link ahead{0.2, {4.0, 0.3, 0.8}};
  const SegmentOptions so;
  const WindowOptions wo;
  std::size_t pieces = 0;
  const auto reads = segment_reads({ahead}, 0.04, pieces);
  const double alone = measure(reads, pieces);
  const WindowPiece w = window_piece(ahead, 0.2, 0.96, 0.04);
  const std::vector<double> prior{window_offset_variance(w, wo.phase_std, so)};
  const std::vector<double> pinned{0.0};
  const double relayed = measure(reads, pieces, &prior), exact = measure(reads, pieces, &pinned);
  std::printf("tag ahead: alone %.2f, offset relayed by the odometry %.2f, pinned %.2f\n", alone, relayed, exact);
  EXPECT_LT(alone, kBar);
  EXPECT_GT(relayed, kBar);
  EXPECT_GT(exact, 10 * relayed);
  // The prior's variance: the phase noise over the window's 25 reads (20
  // independent: 0.96 m over 5 cm) and k^2 x 0.02^2 x (0.2 + 0.96 / 3) on
  // the range (the heading's walk adds its lateral part, 0.5 % here).
  const double k2 = kWavenumber * kWavenumber, position = 0.02 * 0.02 * w.radial2 * (0.2 + 0.96 / 3);
  EXPECT_GT(prior[0], wo.phase_std * wo.phase_std / 20 + k2 * position);
  EXPECT_LT(prior[0], 1.01 * (wo.phase_std * wo.phase_std / 20 + k2 * position));
}

// The offset prior's odometry term against the discrete sum it stands
// for: the covariance of the mean of n reads' antenna errors, a random
// walk over the lever (position: cov min(d_i, d_j) per m; a heading walk's
// lateral drift: d_i^2 d_j / 2 - d_i^3 / 6 for d_i <= d_j).
TEST(SegmentInformation, TheWindowsOffsetPriorIsTheMeanOfTheRandomWalkOverItsLevers) {
  SegmentOptions so;
  so.fit.read_correlation_m = 1e-9;  // every read independent: the phase noise term is phase_std^2 / n
  const double phase_std = 0.15, a = 0.3, l = 0.9;
  const int n = 901;
  double position = 0, lateral = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double di = a + l * i / (n - 1), dj = a + l * j / (n - 1), lo = std::min(di, dj), hi = std::max(di, dj);
      position += lo;
      lateral += lo * lo * hi / 2 - lo * lo * lo / 6;
    }
  position /= double(n) * n, lateral /= double(n) * n;
  for (const double radial2 : {1.0, 0.6})
    for (const double lateral2 : {0.0, 0.5}) {
      WindowPiece w;
      w.reads = n, w.near_m = a, w.span_m = l, w.radial2 = radial2, w.lateral2 = lateral2, w.wavenumber = kWavenumber;
      const double expected = phase_std * phase_std / n +
                              kWavenumber * kWavenumber *
                                  (so.odometry_std_xy * so.odometry_std_xy * radial2 * position +
                                   so.odometry_std_yaw * so.odometry_std_yaw * lateral2 * lateral);
      // The continuous form against n = 901 levers: (1 / n) of the spread.
      EXPECT_NEAR(window_offset_variance(w, phase_std, so) / expected, 1.0, 2e-3) << radial2 << " " << lateral2;
    }
  EXPECT_TRUE(std::isinf(window_offset_variance(WindowPiece{}, phase_std, so)));
}

// A segment of N reads of one link at a known geometry: the information
// on the pose, its offset eliminated under a prior, against the Schur
// complement of the whole (pose, offset) information built from the
// range's derivatives written out here.
TEST(SegmentInformation, NReadsAtAKnownGeometryCarryTheInformationComputedByHand) {
  const double phase_std = 0.15, correlation = 0.05, prior_variance = 0.3;
  const Eigen::Vector3d tag(1.5, 2.0, 1.2);
  const int n = 12;
  const double h = 0.0125;  // a read every 1.25 cm: 4 per correlation length
  const core::Pose2D pose{0.4, -0.3, 0.7};
  std::vector<PoseFitRead> reads;
  Eigen::Matrix4d full = Eigen::Matrix4d::Zero();
  const double independent = (n - 1) * h * n / (n - 1) / correlation;  // 3 of 12
  const double w = independent / n / (phase_std * phase_std);
  for (int k = 0; k < n; ++k) {
    PoseFitRead r;
    r.antenna = {-0.15 + k * h, 0.25};
    r.antenna_z = 0.5;
    r.tag = tag;
    r.wavenumber = kWavenumber;
    reads.push_back(r);
    const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
    const Eigen::Vector3d a(pose.x + c * r.antenna.x() - s * r.antenna.y(), pose.y + s * r.antenna.x() + c * r.antenna.y(), 0.5);
    const Eigen::Vector3d u = (a - tag) / (a - tag).norm();
    // d a / d yaw = (-s ax - c ay, c ax - s ay)
    const Eigen::Vector4d j(kWavenumber * u.x(), kWavenumber * u.y(),
                            kWavenumber * (u.x() * (-s * r.antenna.x() - c * r.antenna.y()) +
                                           u.y() * (c * r.antenna.x() - s * r.antenna.y())),
                            1.0);
    full += w * j * j.transpose();
  }
  for (const double variance : {prior_variance, std::numeric_limits<double>::infinity()}) {
    // The offset's row and column eliminated: A - b b^T / c.
    const Eigen::Matrix3d a = full.topLeftCorner<3, 3>();
    const Eigen::Vector3d b = full.topRightCorner<3, 1>();
    const Eigen::Matrix3d expected = a - b * b.transpose() / (full(3, 3) + 1.0 / variance);
    const std::vector<double> v{variance};
    const Eigen::Matrix3d info = moving_information(reads, 1, pose, phase_std, correlation, &v);
    EXPECT_LT((info - expected).norm(), 1e-9 * expected.norm()) << variance << "\n" << info << "\n" << expected;
  }
}

// The rule asks how much of the path is read, not how often: halving the
// reader's rate where it reads a link several times per correlation length
// changes nothing of the decision, and neither does doubling the
// correlation length, though it halves the information, on segments
// clearly on either side of the bar.
TEST(SegmentInformation, HalfTheReadRateOrTwiceTheCorrelationLengthDecideAlike) {
  const std::vector<Link> ahead{{0.2, {4.0, 0.3, 0.8}}};
  for (const auto& links : {kCorridor, ahead}) {
    const double base = rule(links, 0.005);
    const bool accepted = base >= kBar;
    EXPECT_EQ(rule(links, 0.01) >= kBar, accepted);
    EXPECT_EQ(rule(links, 0.005, nullptr, 0.1) >= kBar, accepted);
    EXPECT_EQ(rule(links, 0.01, nullptr, 0.1) >= kBar, accepted);
  }
  EXPECT_GE(rule(kCorridor, 0.005), kBar);
  EXPECT_LT(rule(ahead, 0.005), kBar);
}

// The whitening: the odometry's heading walk carried into the lateral
// position over the window, and its covariance with the heading.
TEST(SegmentInformation, TheOdometrysWalkMovesTheEndSidewaysAsItsHeadingDrifts) {
  const SegmentOptions so;
  const double l = 1.0, yaw = M_PI / 2;  // heading +y: lateral is -x
  const Eigen::Matrix3d q = odometry_walk_covariance(l, yaw, so);
  const double xy = so.odometry_std_xy * so.odometry_std_xy, th = so.odometry_std_yaw * so.odometry_std_yaw;
  EXPECT_NEAR(q(0, 0), xy * l + th * l * l * l / 3, 1e-15);
  EXPECT_NEAR(q(1, 1), xy * l, 1e-15);
  EXPECT_NEAR(q(0, 2), -th * l * l / 2, 1e-15);
  EXPECT_NEAR(q(1, 2), 0.0, 1e-15);
  EXPECT_NEAR(q(2, 2), th * l, 1e-15);
  // A pose information of 1 / q along the lateral-heading pair alone
  // reaches exactly the bar.
  const Eigen::Matrix3d info = q.inverse();
  EXPECT_NEAR(information_over_odometry(info, l, yaw, so), 1.0, 1e-9);
}

// A segment refused for too little information is no evidence that the
// track is right: it must not cancel the doubts that contradicting
// segments raised. The robot drives along a corridor; every other segment
// reads two side tags with phases no pose explains (a wrong track's, or
// bad data: each raises the doubts), the ones between read two tags 20 m
// ahead (fresh pieces, the window no longer than the segment: nothing of
// the pose, and the prediction fits them). Counted as agreeing, those
// kept the doubts at 0-1 and the estimator was never lost; leaving them
// alone, the fourth contradiction makes it lost ([segment] lost_after).
TEST(SegmentInformation, ARefusedSegmentLeavesTheDoubtsAsTheyAre) {
  core::TagMap tags;
  for (int i = 0; i <= 8; ++i) {
    tags.add({"L" + std::to_string(i), 0.5 * i, 1.1, 0.8, core::TagRole::kReference});
    tags.add({"R" + std::to_string(i), 0.5 * i, -1.1, 0.8, core::TagRole::kReference});
  }
  tags.add({"AHEAD1", 20.0, 0.6, 0.8, core::TagRole::kReference});
  tags.add({"AHEAD2", 20.0, -0.6, 0.8, core::TagRole::kReference});
  core::AntennaMounts mounts(2);
  mounts[0].port = 1, mounts[0].y = 0.2, mounts[0].z = 0.8, mounts[0].yaw = M_PI / 2;
  mounts[1].port = 2, mounts[1].y = -0.2, mounts[1].z = 0.8, mounts[1].yaw = -M_PI / 2;
  SegmentOptions so;
  so.min_reads = 0;
  so.min_information = 1.0;
  WindowOptions wo;
  wo.length_m = 0.01;
  SegmentPoseEstimator est(tags, mounts, so, wo, GlobalStartOptions{}, core::Pose2D{0.0, 0.0, 0.0});
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.05);
  std::uniform_real_distribution<double> any(0.0, 2 * M_PI);
  const double speed = 0.3, dt = 0.02;  // 6 mm per odometry sample
  const auto read = [&](const std::string& epc, int port, double t, double x, bool explained) {
    const core::Tag& tag = *tags.find(epc);
    const auto& m = mounts[port - 1];
    const double d = (Eigen::Vector3d(x + m.x, m.y, m.z) - Eigen::Vector3d(*tag.x, *tag.y, *tag.z)).norm();
    core::RfidRead r;
    r.t = t, r.epc = epc, r.antenna = port, r.rssi = -50;
    r.phase = explained ? wrap_phase(round_trip_phase(d, r.freq) + 0.7 + noise(rng)) : any(rng);
    return r;
  };
  std::size_t segments = 0, refused = 0, contradicted = 0;
  double since = 0;  // travel since the last segment
  for (int k = 0; k * dt * speed <= 4.0 && est.counts().lost == 0; ++k) {
    const double t = k * dt, x = speed * t;
    // Reads well inside a segment, so that each segment gets one kind.
    std::vector<core::RfidRead> reads;
    if (since > 0.02 && since < 0.12) {
      const int nearest = static_cast<int>(std::lround(x / 0.5));
      for (double s = 0; s < dt - 1e-9; s += dt / 2) {
        if (segments % 2 == 1) {
          reads.push_back(read("L" + std::to_string(nearest), 1, t + s, x + speed * s, false));
          reads.push_back(read("R" + std::to_string(nearest), 2, t + s, x + speed * s, false));
        } else {
          reads.push_back(read("AHEAD1", 1, t + s, x + speed * s, true));
          reads.push_back(read("AHEAD2", 2, t + s, x + speed * s, true));
        }
      }
    }
    est.add_reads(reads);
    since += speed * dt;
    if (const auto e = est.add_odometry(t, {x, 0.0, 0.0})) {
      refused += e->reason == "too little information in the segment's reads";
      contradicted += e->reason == "phase residual too large";
      ++segments;
      since = 0;
    }
  }
  std::printf("segments %zu: refused %zu, contradicting %zu, lost %zu\n", segments, refused, contradicted,
              est.counts().lost);
  EXPECT_GE(refused, 3u);
  EXPECT_EQ(contradicted, so.lost_after);
  EXPECT_EQ(est.counts().lost, 1u);
}

TEST(SegmentInformation, ReadsThatDoNotMoveCarryNone) {
  std::size_t pieces = 0;
  auto reads = segment_reads(kCorridor, 0.01, pieces);
  for (auto& r : reads) r.moves = false;  // the window's older reads
  EXPECT_EQ(moving_information(reads, pieces, {0, 0, 0}, 0.15, 0.05).norm(), 0.0);
}

}  // namespace
}  // namespace relock::rfid
