// Known-answer tests of the segment acceptance rule ([segment]
// min_information): the information a segment's own reads carry on its
// pose depends on the links read and their aperture, not on how many reads
// the reader's rate and the robot's speed put into the segment.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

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

// The estimator's measure: each piece's travel given, as the estimator
// gives it (here every piece is the segment's own: nothing pins it).
double measure(const std::vector<PoseFitRead>& r, std::size_t pieces, const std::vector<double>& travel) {
  const SegmentOptions so;
  const WindowOptions wo;
  const Eigen::Matrix3d info = moving_information(r, pieces, {0, 0, 0}, wo.phase_std, so.fit.read_correlation_m, &travel);
  return information_over_odometry(info, std::max(wo.length_m, so.length_m), so);
}

double rule(const std::vector<Link>& links, double spacing, std::size_t* reads = nullptr) {
  std::size_t pieces = 0;
  const auto r = segment_reads(links, spacing, pieces);
  if (reads) *reads = r.size();
  const double travel = (static_cast<double>(r.size() / pieces) - 1) * spacing;
  return measure(r, pieces, std::vector<double>(pieces, travel));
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

TEST(SegmentInformation, APieceTheWindowReadBeforePinsItsOffset) {
  // The tag 4 m ahead again, read every 4 cm, but its piece began 1 m
  // back, where the window placed its reads: with the offset known, the
  // range itself measures the pose along the line to the tag (k = 36 rad
  // per m of range: 4 mm at 0.15 rad), far better than the odometry relays
  // it (2 cm over the window).
  const Link ahead{0.2, {4.0, 0.3, 0.8}};
  std::size_t pieces = 0;
  auto reads = segment_reads({ahead}, 0.04, pieces);
  const double alone = measure(reads, pieces, {0.12});
  for (int k = 0; k < 25; ++k) {
    PoseFitRead r = reads.front();
    r.moves = false;
    r.antenna = {-1.16 + 0.04 * k, 0.2};  // world frame: the anchor is at the origin
    reads.insert(reads.begin() + k, r);
  }
  const double pinned = measure(reads, pieces, {1.12});
  EXPECT_LT(alone, kBar);
  EXPECT_GT(pinned, kBar);
}

TEST(SegmentInformation, ReadsThatDoNotMoveCarryNone) {
  std::size_t pieces = 0;
  auto reads = segment_reads(kCorridor, 0.01, pieces);
  for (auto& r : reads) r.moves = false;  // the window's older reads
  EXPECT_EQ(moving_information(reads, pieces, {0, 0, 0}, 0.15, 0.05).norm(), 0.0);
}

}  // namespace
}  // namespace relock::rfid
