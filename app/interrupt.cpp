#include "app/interrupt.hpp"

#include <csignal>
#include <cstddef>

namespace resos::app {

std::atomic<bool> interrupt_requested{false};
std::atomic<int> interrupt_signal{0};

namespace {

constexpr int interrupt_signals[2] = {SIGINT, SIGTERM};
std::atomic<bool> interrupt_handled[2];  // on_interrupt is installed for interrupt_signals[k]
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free, "used in a signal handler");

extern "C" void on_interrupt(int signal_number) {
  interrupt_signal.store(signal_number);
  interrupt_requested.store(true);
  for (std::size_t k = 0; k < 2; ++k)  // the next one ends the process; ignored ones stay ignored
    if (interrupt_handled[k].load()) std::signal(interrupt_signals[k], SIG_DFL);
}

}  // namespace

InterruptHandler::InterruptHandler() {
  interrupt_requested.store(false);
  for (std::size_t k = 0; k < 2; ++k) {
    previous_[k] = std::signal(interrupt_signals[k], on_interrupt);
    if (previous_[k] == SIG_IGN) std::signal(interrupt_signals[k], SIG_IGN);
    interrupt_handled[k].store(previous_[k] != SIG_IGN);
  }
}

InterruptHandler::~InterruptHandler() {
  for (std::size_t k = 0; k < 2; ++k) {
    interrupt_handled[k].store(false);
    std::signal(interrupt_signals[k], previous_[k]);
  }
}

}  // namespace resos::app
