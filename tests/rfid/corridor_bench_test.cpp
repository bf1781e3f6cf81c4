// The three tag localizers on the simulated corridor_bench run, with the true trajectory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "relock/eval/statistics.h"
#include "relock/io/antennas_ini.h"
#include "relock/io/csv_recording.h"
#include "relock/io/tags_csv.h"
#include "relock/io/tum.h"
#include "relock/rfid/tag_localization.h"

namespace relock::rfid {
namespace {

struct Bench {
  io::CsvRecording rec;
  core::Trajectory truth;
  core::TagMap tags;
  core::AntennaMounts antennas;
};

const Bench& bench() {
  static const Bench b = [] {
    const std::string base = std::string(RELOCK_SOURCE_DIR) + "/rawlogs/corridor_bench";
    return Bench{io::read_recording(base + ".rawlog"), io::read_tum(base + ".gt.tum"),
                 io::read_tags_csv(base + ".tags.csv"), io::read_antennas_ini(base + ".antennas.ini")};
  }();
  return b;
}

double median(const std::vector<double>& v) { return eval::percentile(v, 0.5); }

std::vector<double> target_errors(const std::vector<TagResult>& results) {
  std::vector<double> e;
  for (const auto& r : results)
    // Only targets with a true position: locate_tags() also localizes every
    // other EPC read, as a target of unknown position.
    if (r.tag.role == core::TagRole::kTarget && r.tag.has_xy() && r.estimate.status == TagStatus::kLocated)
      e.push_back((r.estimate.position - Eigen::Vector3d(*r.tag.x, *r.tag.y, *r.tag.z)).norm());
  return e;
}

TEST(CorridorBench, PhaseReLockReachesTheMultipathFloor) {
  const Bench& b = bench();
  TagLocalizationOptions o;
  const auto results = locate_tags(b.rec.reads, b.truth, b.antennas, b.tags, o);
  const auto errors = target_errors(results);
  ASSERT_GE(errors.size(), 60u);  // of 73 targets
  EXPECT_LE(median(errors), 0.05);
  // What is left is the multipath's floor, not the method's: the fit started
  // at the true position ends where the fit from beside the phase minimum does.
  const PhaseReLock relock;
  const auto per_tag = assemble_tag_reads(b.rec.reads, b.truth, b.antennas);
  for (const auto& r : results) {
    if (r.estimate.status != TagStatus::kLocated) continue;
    const auto from_truth = relock.locate_from(per_tag.at(r.tag.epc), r.tag.z, {*r.tag.x, *r.tag.y, *r.tag.z});
    EXPECT_LT((from_truth.position - r.estimate.position).norm(), 0.01) << r.tag.epc;
  }
}

TEST(CorridorBench, PhaseReLockIsNoWorseThanHolographicAtOneCentimetre) {
  const Bench& b = bench();
  // Every third target keeps the grid search short; the holographic search
  // runs at 4 cm (below lambda / 8, so it cannot step over the main lobe)
  // and then at 1 cm around its best cell.
  core::TagMap some;
  std::size_t i = 0;
  for (const auto& t : b.tags.tags())
    if (t.role == core::TagRole::kTarget && i++ % 3 == 0) some.add(t);
  TagLocalizationOptions relock, holo;
  holo.method = TagMethod::kHolographic;
  holo.holographic.refine = true;
  holo.holographic.coarse = 0.04;
  holo.holographic.spacing = 0.01;
  const auto a = target_errors(locate_tags(b.rec.reads, b.truth, b.antennas, some, relock));
  const auto h = target_errors(locate_tags(b.rec.reads, b.truth, b.antennas, some, holo));
  ASSERT_GE(h.size(), 20u);
  std::printf("median error: phase relock %.5f m, holographic %.5f m\n", median(a), median(h));
  EXPECT_LE(median(a), median(h)) << "relock " << median(a) << " holographic " << median(h);
}

TEST(CorridorBench, FingerprintingIsAsGoodAsPublished) {
  const Bench& b = bench();
  TagLocalizationOptions o;
  o.method = TagMethod::kFingerprint;
  const auto errors = target_errors(locate_tags(b.rec.reads, b.truth, b.antennas, b.tags, o));
  ASSERT_GE(errors.size(), 60u);
  EXPECT_LE(median(errors), 0.20);  // published: 15-20 cm
}

TEST(CorridorBench, TagsSeenOnOneSideOnlyAreNeverConfidentlyWrong) {
  const Bench& b = bench();
  // Stop the run halfway along the bench: the tags near the stop are read on
  // their approach only.
  const double t_stop = b.truth.start_time() + 0.5 * (b.truth.end_time() - b.truth.start_time());
  std::vector<core::RfidRead> first_half;
  for (const auto& r : b.rec.reads)
    if (r.t < t_stop) first_half.push_back(r);
  TagLocalizationOptions o;
  const auto results = locate_tags(first_half, b.truth, b.antennas, b.tags, o);
  std::size_t flagged = 0;
  for (const auto& r : results) {
    if (r.estimate.status == TagStatus::kLocated) {
      EXPECT_LT((r.estimate.position - Eigen::Vector3d(*r.tag.x, *r.tag.y, *r.tag.z)).norm(), 0.05)
          << r.tag.epc << " located but wrong (position std " << r.estimate.position_std << " m, "
          << r.estimate.reason << ")";
    }
    flagged += r.estimate.status == TagStatus::kUnreliable && r.estimate.one_sided;
  }
  EXPECT_GE(flagged, 2u);
}

}  // namespace
}  // namespace relock::rfid
