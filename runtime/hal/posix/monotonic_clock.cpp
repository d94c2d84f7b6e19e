// The HAL's clock on a POSIX system: CLOCK_MONOTONIC, shared by the pty firmware (hal_posix.cpp)
// and the in-process one (runtime/hal/inproc), so both time their budgets the same way.
#include <time.h>

#include "hal/hal.hpp"

namespace virhc::hal {

std::uint64_t now_us() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1000000u + static_cast<std::uint64_t>(ts.tv_nsec) / 1000u;
}

void mark_time() {}  // a POSIX clock has no phase to restart

}  // namespace virhc::hal
