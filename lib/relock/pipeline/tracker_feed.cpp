#include "relock/pipeline/tracker_feed.h"

#include "relock/core/concurrency.h"

#include <algorithm>
#include <limits>
#include <tuple>

namespace relock::pipeline {

TrackerFeed::TrackerFeed(std::vector<tracking::Tracker*> trackers, unsigned threads, std::size_t block_events,
                         std::size_t max_blocks)
    : trackers_(std::move(trackers)),
      block_events_(std::max<std::size_t>(1, block_events)),
      max_blocks_(std::max<std::size_t>(1, max_blocks)),
      next_block_(trackers_.size(), 0),
      busy_(trackers_.size(), 0),
      failed_(trackers_.size(), 0) {
  // More threads than trackers would only wait.
  const std::size_t n = std::min<std::size_t>(core::resolve_threads(threads), trackers_.size());
  if (n > 1)
    for (std::size_t i = 0; i < n; ++i) workers_.emplace_back([this] { work(); });
}

TrackerFeed::~TrackerFeed() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  changed_.notify_all();
  for (auto& w : workers_) w.join();
}

void TrackerFeed::push(io::RawlogEvent event) {
  if (workers_.empty()) {
    // One thread: as the events come, in the trackers' order.
    for (auto* t : trackers_) t->process(event);
    return;
  }
  current_.events.push_back(std::move(event));
  if (current_.events.size() >= block_events_) hand_over();
}

void TrackerFeed::hand_over() {
  auto block = std::make_shared<const Block>(std::move(current_));
  current_ = Block{};
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return blocks_.size() < max_blocks_ || !failures_.empty(); });
  rethrow_if_failed(lock);
  blocks_.push_back(std::move(block));
  lock.unlock();
  changed_.notify_all();
}

void TrackerFeed::finish() {
  if (workers_.empty()) return;
  if (!current_.events.empty()) hand_over();
  std::unique_lock<std::mutex> lock(mutex_);
  closed_ = true;
  changed_.notify_all();
  const std::size_t end = first_block_ + blocks_.size();
  changed_.wait(lock, [&] {
    if (!failures_.empty()) return true;
    for (std::size_t t = 0; t < trackers_.size(); ++t)
      if (next_block_[t] < end) return false;
    return true;
  });
  rethrow_if_failed(lock);
}

bool TrackerFeed::settled() const {
  std::size_t block = std::numeric_limits<std::size_t>::max();
  for (const auto& f : failures_) block = std::min(block, f.block);
  for (std::size_t t = 0; t < trackers_.size(); ++t)
    if (!failed_[t] && (busy_[t] || next_block_[t] <= block)) return false;
  return true;
}

void TrackerFeed::rethrow_if_failed(std::unique_lock<std::mutex>& lock) {
  if (failures_.empty()) return;
  // The others finish the failing block first: which failure comes first
  // in the events' order is then known, whatever the threads' timing.
  changed_.wait(lock, [&] { return settled(); });
  const auto first = std::min_element(failures_.begin(), failures_.end(), [](const Failure& a, const Failure& b) {
    return std::tie(a.block, a.event, a.tracker) < std::tie(b.block, b.event, b.tracker);
  });
  std::rethrow_exception(first->error);
}

void TrackerFeed::work() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    std::size_t stop_block = std::numeric_limits<std::size_t>::max();
    for (const auto& f : failures_) stop_block = std::min(stop_block, f.block);
    // The tracker furthest behind that has a block to take.
    std::size_t pick = trackers_.size();
    for (std::size_t t = 0; t < trackers_.size(); ++t) {
      if (busy_[t] || failed_[t] || next_block_[t] >= first_block_ + blocks_.size() || next_block_[t] > stop_block) continue;
      if (pick == trackers_.size() || next_block_[t] < next_block_[pick]) pick = t;
    }
    if (stopping_) return;
    if (pick == trackers_.size()) {
      changed_.wait(lock);
      continue;
    }
    busy_[pick] = 1;
    const std::size_t number = next_block_[pick];
    const std::shared_ptr<const Block> block = blocks_[number - first_block_];
    lock.unlock();
    std::size_t i = 0;
    std::exception_ptr error;
    try {
      for (; i < block->events.size(); ++i) trackers_[pick]->process(block->events[i]);
    } catch (...) {
      error = std::current_exception();
    }
    lock.lock();
    busy_[pick] = 0;
    ++next_block_[pick];
    if (error) {
      failed_[pick] = 1;
      failures_.push_back({number, i, pick, error});
    }
    // Blocks every tracker is done with are let go.
    std::size_t oldest = std::numeric_limits<std::size_t>::max();
    for (std::size_t t = 0; t < trackers_.size(); ++t)
      if (!failed_[t]) oldest = std::min(oldest, next_block_[t]);
    while (!blocks_.empty() && first_block_ < oldest) blocks_.pop_front(), ++first_block_;
    changed_.notify_all();
  }
}

}  // namespace relock::pipeline
