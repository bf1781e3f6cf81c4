#pragma once

#include <exception>

namespace relock {

/// A run stopped by SIGINT or SIGTERM. Not a relock::Error on purpose: code
/// that turns an Error into a warning and carries on must not swallow it.
class Interrupted : public std::exception {
 public:
  explicit Interrupted(int signal_number) : signal_(signal_number) {}
  const char* what() const noexcept override { return "interrupted"; }
  int signal_number() const { return signal_; }

 private:
  int signal_;
};

/// Records that `signal_number` asked the process to stop. Async-signal-safe:
/// it only stores into a lock-free atomic, so a signal handler may call it.
void request_interrupt(int signal_number) noexcept;

/// The signal that asked to stop, 0 if none.
int interrupt_requested() noexcept;

/// Throws Interrupted once a stop was requested. The long loops (reading a
/// recording, simulating, localizing tags, reading CSV rows, writing a
/// rawlog) call it, so that an interrupted command unwinds through the
/// destructors that remove its temporaries.
void throw_if_interrupted();

/// Installs handlers for SIGINT and SIGTERM that call request_interrupt (and
/// nothing else); a second signal ends the process the default way (for a
/// call blocked in the kernel). For programs: the library never installs
/// them itself.
void install_interrupt_handlers();

}  // namespace relock
