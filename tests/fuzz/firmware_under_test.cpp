// The firmware loop under test, compiled from its own source (runtime/firmware/firmware.cpp)
// so that the harness can put the loop's globals back into their power-up state before
// every input: libFuzzer runs all inputs in one process, and the firmware keeps static
// state (mode, configuration, EKF, optimizer warm start, streamed reference, counters,
// the input queue and the ESTOP lookahead decoder). A firmware::reset_for_test() in
// runtime/firmware would make this file unnecessary (and could not miss a new global).
#include <new>

#include "firmware.cpp"  // NOLINT(bugprone-suspicious-include): on purpose, see above

namespace virhc::firmware::fuzz {

void reset_globals() {
  g_core.~ControlCore();
  new (&g_core) ControlCore(&hal_clock);
  g_decoder.~FrameDecoder();
  new (&g_decoder) proto::FrameDecoder();
  g_lookahead.~FrameDecoder();
  new (&g_lookahead) proto::FrameDecoder();
  g_pending_head = g_pending_tail = 0;
  g_last_look_us = 0;
  g_estops_ahead = 0;
  g_faults = LinkFaults{};
  g_target = Target::Host;
}

}  // namespace virhc::firmware::fuzz
