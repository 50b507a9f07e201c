#pragma once
// Ctrl-C (SIGINT) or SIGTERM during a long command (resos estimate, resos optimise): the first
// raises interrupt_requested, which the estimate polls (EstimateOptions::stop: it stops at the
// next progress report, what it finished stays kept); a second one ends the process at once.
#include <atomic>

namespace resos::app {

extern std::atomic<bool> interrupt_requested;
extern std::atomic<int> interrupt_signal;  // the signal that raised it

// 128 + the signal, as a shell reports a process ended by it (130 for Ctrl-C, 143 for SIGTERM).
inline int interrupt_exit_status() { return 128 + interrupt_signal.load(); }

// The handler for SIGINT and SIGTERM while it lives, the previous handlers afterwards; lowers
// interrupt_requested when installed. A signal the caller ignores stays ignored (a shell ignores
// SIGINT in background jobs).
class InterruptHandler {
 public:
  InterruptHandler();
  ~InterruptHandler();
  InterruptHandler(const InterruptHandler&) = delete;
  InterruptHandler& operator=(const InterruptHandler&) = delete;

 private:
  void (*previous_[2])(int);
};

}  // namespace resos::app
