#pragma once

#include <cstddef>
#include <functional>

namespace relock::core {

/// The number of threads a `threads` option asks for: itself, or the
/// machine's hardware concurrency for 0 (at least 1).
unsigned resolve_threads(unsigned threads);

/// Runs task(0) ... task(n - 1), on up to `threads` threads (all in the
/// caller's thread for 1, in order). `poll`, when given, is called from the
/// caller's thread about every 100 ms while the tasks run elsewhere (progress
/// reports: the callback need not be thread-safe). The exception of the
/// lowest-numbered task that threw is rethrown once all have ended: the
/// same error whatever the scheduling.
void run_tasks(std::size_t n, unsigned threads, const std::function<void(std::size_t)>& task,
               const std::function<void()>& poll = {});

}  // namespace relock::core
