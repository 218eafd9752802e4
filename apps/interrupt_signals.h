// SIGINT (Ctrl-C) and SIGTERM during a render: the first one sets a flag
// that every pass polls (the render stops at the next safe point and writes
// what it has), and restores the default action of both, so a second one
// ends the process at once. The handler does nothing else: an atomic store
// and sigaction() are async-signal-safe. A SIGINT the process was started
// ignoring (a background job of a script, nohup) stays ignored, as the
// shell intends.
#pragma once

#include <signal.h>

#include <atomic>

namespace caustica {

namespace interrupt_detail {

static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free,
              "the signal handler needs lock-free atomics");
inline std::atomic<bool> flag{false};
inline std::atomic<int> signal_number{0};
inline std::atomic<bool> sigint_ignored{false};

extern "C" inline void on_interrupt_signal(int sig) {
    signal_number.store(sig);
    flag.store(true);
    struct sigaction fallback {};
    fallback.sa_handler = SIG_DFL;
    sigemptyset(&fallback.sa_mask);
    sigaction(SIGTERM, &fallback, nullptr);
    if (!sigint_ignored.load()) sigaction(SIGINT, &fallback, nullptr);
}

}  // namespace interrupt_detail

// Installs the handler for SIGINT and SIGTERM for its lifetime (one at a
// time), then restores the previous actions.
class InterruptSignals {
  public:
    InterruptSignals() {
        interrupt_detail::flag = false;
        interrupt_detail::signal_number = 0;
        struct sigaction action {};
        action.sa_handler = interrupt_detail::on_interrupt_signal;
        // The writes after a first signal go on: a slow system call it
        // interrupted is restarted instead of failing with EINTR.
        action.sa_flags = SA_RESTART;
        sigemptyset(&action.sa_mask);
        sigaddset(&action.sa_mask, SIGINT);
        sigaddset(&action.sa_mask, SIGTERM);
        sigaction(SIGINT, nullptr, &previous_int_);
        interrupt_detail::sigint_ignored = previous_int_.sa_handler == SIG_IGN;
        if (!interrupt_detail::sigint_ignored) sigaction(SIGINT, &action, nullptr);
        sigaction(SIGTERM, &action, &previous_term_);
    }
    ~InterruptSignals() {
        sigaction(SIGINT, &previous_int_, nullptr);
        sigaction(SIGTERM, &previous_term_, nullptr);
    }
    InterruptSignals(const InterruptSignals&) = delete;
    InterruptSignals& operator=(const InterruptSignals&) = delete;

    const std::atomic<bool>* flag() const { return &interrupt_detail::flag; }
    bool interrupted() const { return interrupt_detail::flag.load(); }
    // "SIGINT" or "SIGTERM", for messages.
    const char* signal_name() const {
        return interrupt_detail::signal_number.load() == SIGTERM ? "SIGTERM" : "SIGINT";
    }

    // The exit status of an interrupted command, after it wrote what it had
    // (both signals: 128 + SIGINT, the shell's status for Ctrl-C).
    static constexpr int kExitStatus = 130;

  private:
    struct sigaction previous_int_ {};
    struct sigaction previous_term_ {};
};

}  // namespace caustica
