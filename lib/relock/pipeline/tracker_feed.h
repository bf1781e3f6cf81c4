#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "relock/io/rawlog_reader.h"
#include "relock/tracking/tracker.h"

namespace relock::pipeline {

/// Feeds every tracker the recording's events in their order, on up to
/// `threads` threads. The trackers are independent given the events (each
/// draws from its own generator), so each one's result is the same whether
/// it runs alone, beside others, or on any thread: `threads` = 1 processes
/// every event in the caller's thread as it is pushed, more hand blocks of
/// events to worker threads, each tracker taking them in order on whichever
/// thread is free. At most `max_blocks` blocks wait for the slowest tracker,
/// so memory stays bounded whatever the length of the recording. A tracker's
/// exception is rethrown to the caller as the sequential run would throw
/// it: the first in the events' order, then in the trackers' order.
class TrackerFeed {
 public:
  TrackerFeed(std::vector<tracking::Tracker*> trackers, unsigned threads, std::size_t block_events = 256,
              std::size_t max_blocks = 16);
  /// Stops the workers (the trackers may be left part-way when finish()
  /// was not reached: an exception unwinding the run).
  ~TrackerFeed();
  TrackerFeed(const TrackerFeed&) = delete;
  TrackerFeed& operator=(const TrackerFeed&) = delete;

  /// The next event. Rethrows the first exception a tracker threw.
  void push(io::RawlogEvent event);
  /// Every event pushed has been processed by every tracker when it returns;
  /// rethrows the first exception a tracker threw.
  void finish();

 private:
  struct Block {
    std::vector<io::RawlogEvent> events;
  };
  void hand_over();  // the current block to the workers
  void work();       // a worker thread's loop
  void rethrow_if_failed(std::unique_lock<std::mutex>& lock);  // waits for the failure to settle
  bool settled() const;      // every tracker failed or got past the failing block

  struct Failure {
    std::size_t block, event, tracker;
    std::exception_ptr error;
  };

  std::vector<tracking::Tracker*> trackers_;
  std::size_t block_events_, max_blocks_;
  Block current_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<std::shared_ptr<const Block>> blocks_;  // not yet processed by every tracker
  std::size_t first_block_ = 0;                       // the number of the oldest block held
  std::vector<std::size_t> next_block_;               // per tracker: the number of its next block
  std::vector<char> busy_;                            // per tracker: a worker has it
  bool closed_ = false, stopping_ = false;
  std::vector<Failure> failures_;
  std::vector<char> failed_;  // per tracker
};

}  // namespace relock::pipeline
