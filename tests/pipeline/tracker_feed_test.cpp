// TrackerFeed: every tracker sees every event in order, on any number of
// threads, and a tracker's exception reaches the caller as the sequential
// run throws it.
#include "relock/pipeline/tracker_feed.h"

#include <gtest/gtest.h>

#include <chrono>
#include <stdexcept>
#include <thread>
#include <string>
#include <vector>

namespace relock::pipeline {
namespace {

// Records the times of the odometry events it is fed; throws at `fail_at`.
class Recorder : public tracking::Tracker {
 public:
  Recorder(std::string name, double fail_at = -1, int sleep_us = 0)
      : name_(std::move(name)), fail_at_(fail_at), sleep_us_(sleep_us) {}
  std::string name() const override { return name_; }
  void process(const io::RawlogEvent& e) override {
    const double t = std::get<io::OdometryEvent>(e).sample.t;
    if (sleep_us_) std::this_thread::sleep_for(std::chrono::microseconds(sleep_us_));
    if (t == fail_at_) throw std::runtime_error(name_ + " failed at " + std::to_string(static_cast<int>(t)));
    seen.push_back(t);
  }
  const core::Trajectory& trajectory() const override { return traj_; }
  const tracking::TrackerReport& report() const override { return report_; }
  std::vector<double> seen;

 private:
  std::string name_;
  double fail_at_;
  int sleep_us_;
  core::Trajectory traj_;
  tracking::TrackerReport report_;
};

io::RawlogEvent odometry_at(double t) {
  io::OdometryEvent o;
  o.sample.t = t;
  return o;
}

TEST(TrackerFeed, EveryTrackerSeesEveryEventInOrderOnAnyNumberOfThreads) {
  for (unsigned threads : {1u, 2u, 3u, 8u}) {
    std::vector<Recorder> r{Recorder("a"), Recorder("b"), Recorder("c")};
    {
      // Small blocks and few of them: the reader waits for the trackers often.
      TrackerFeed feed({&r[0], &r[1], &r[2]}, threads, 7, 2);
      for (int i = 0; i < 1000; ++i) feed.push(odometry_at(i));
      feed.finish();
    }
    for (const auto& t : r) {
      ASSERT_EQ(t.seen.size(), 1000u) << t.name() << ", " << threads << " threads";
      for (int i = 0; i < 1000; ++i) ASSERT_EQ(t.seen[i], i) << t.name() << ", " << threads << " threads";
    }
  }
}

// The sequential run throws the first failure in the events' order: b's at
// event 500, before a's at 600 and c's at 700, though b is slow and a and c
// (up to 64 blocks ahead) fail first in time.
std::string first_error(unsigned threads) {
  Recorder a("a", 600), b("b", 500, 20), c("c", 700);
  try {
    TrackerFeed feed({&a, &b, &c}, threads, 16, 64);
    for (int i = 0; i < 1000; ++i) feed.push(odometry_at(i));
    feed.finish();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

TEST(TrackerFeed, ATrackersExceptionIsTheOneTheSequentialRunThrows) {
  EXPECT_EQ(first_error(1), "b failed at 500");
  for (unsigned threads : {2u, 3u})
    for (int repeat = 0; repeat < 5; ++repeat) ASSERT_EQ(first_error(threads), "b failed at 500") << threads << " threads";
}

TEST(TrackerFeed, OfTwoFailuresAtOneEventTheFirstTrackersIsThrown) {
  for (unsigned threads : {1u, 2u}) {
    Recorder a("a"), b("b", 300), c("c", 300);
    std::string what;
    try {
      TrackerFeed feed({&a, &b, &c}, threads, 5, 3);
      for (int i = 0; i < 400; ++i) feed.push(odometry_at(i));
      feed.finish();
    } catch (const std::exception& e) {
      what = e.what();
    }
    EXPECT_EQ(what, "b failed at 300") << threads << " threads";
  }
}

}  // namespace
}  // namespace relock::pipeline
