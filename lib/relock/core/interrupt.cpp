#include "relock/core/interrupt.h"

#include <atomic>
#include <csignal>

namespace relock {

namespace {

std::atomic<int> requested{0};
static_assert(std::atomic<int>::is_always_lock_free, "a signal handler may only touch a lock-free atomic");

// The first signal asks the loops to stop; a second one, if the process
// has not stopped (a call blocked in the kernel), ends it the default way.
// Both branches are async-signal-safe.
extern "C" void on_stop_signal(int signal_number) {
  if (interrupt_requested() != 0) {
    std::signal(signal_number, SIG_DFL);
    std::raise(signal_number);
    return;
  }
  request_interrupt(signal_number);
}

}  // namespace

void request_interrupt(int signal_number) noexcept {
  int none = 0;
  requested.compare_exchange_strong(none, signal_number, std::memory_order_relaxed);
}

int interrupt_requested() noexcept { return requested.load(std::memory_order_relaxed); }

void throw_if_interrupted() {
  if (const int s = interrupt_requested()) throw Interrupted(s);
}

void install_interrupt_handlers() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // blocking reads and writes go on; the loops see the flag
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

}  // namespace relock
