#include "relock/core/concurrency.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <exception>
#include <future>
#include <thread>
#include <vector>

namespace relock::core {

unsigned resolve_threads(unsigned threads) {
  return threads > 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
}

void run_tasks(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& task,
               const std::function<void()>& poll) {
  std::vector<std::exception_ptr> failed(n);
  std::atomic<std::size_t> next{0};
  const auto work = [&] {
    for (std::size_t k; (k = next++) < n;) {
      try {
        task(k);
      } catch (...) {
        failed[k] = std::current_exception();
      }
    }
  };
  const std::size_t workers = std::min<std::size_t>(n, resolve_threads(threads));
  if (workers <= 1) {
    work();
  } else {
    std::vector<std::future<void>> running;
    for (std::size_t i = 0; i < workers; ++i) running.push_back(std::async(std::launch::async, work));
    for (auto& w : running)
      while (w.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready)
        if (poll) poll();
  }
  for (const auto& e : failed)
    if (e) std::rethrow_exception(e);
}

}  // namespace relock::core
