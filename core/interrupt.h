// Interrupting long computations: a flag (set by a signal handler, e.g.
// Ctrl-C) that the shooting pass, the map builds and the gathering pass poll
// between small units of work.
#pragma once

#include <atomic>
#include <stdexcept>
#include <string>

namespace caustica {

// Thrown by a build that saw the flag, so that no half-built photon list or
// map escapes; the render job catches it and keeps the samples it has.
// `during` names the computation ("the shooting pass").
class Interrupted : public std::runtime_error {
  public:
    explicit Interrupted(const char* during)
        : std::runtime_error(std::string("interrupted during ") + during), during_(during) {}
    const char* during() const { return during_; }

  private:
    const char* during_;
};

inline bool interrupt_requested(const std::atomic<bool>* flag) {
    return flag && flag->load(std::memory_order_relaxed);
}

inline void throw_if_interrupted(const std::atomic<bool>* flag, const char* during) {
    if (interrupt_requested(flag)) throw Interrupted(during);
}

}  // namespace caustica
