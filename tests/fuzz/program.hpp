// The input format of fuzz_firmware: a small program that the harness turns into valid
// frames (correct COBS and CRC), so that the fuzzer spends its time in the firmware's
// logic rather than in front of the CRC. tests/fuzz/make_seeds.py writes the same format.
//
//   header (3 bytes): call_us = 20 + 8*b0 (clock advance per now_us() call),
//                     byte_us = b1 & 0x7f (per byte read), chunk = 1 + b2 (bytes per read)
//   then ops, each an opcode byte (taken modulo kNumOps) and its operands:
//
//   0 CFG_T   tmpl u8, npatch u8 (& 3), npatch x (slot u8, kind u8, [8 bytes if kind >= 0xF0])
//             CONFIGURE from template tmpl % kNumTemplates; each patch sets slot % kNumSlots
//             (0 controller, 1 flags, 2 horizon, 3 max_iterations, 4 rate_hz, 5 budget_us,
//             6 tolerance, 7 duration_s, then every array entry in wire order: 8..15 q_diag,
//             16..17 r_diag, 18..25 p_diag, 26..31 limits, 32..36 reference, 37..40 meas_std,
//             41..48 proc_std, 49 watchdog_s) to: kind < 0x40 an interesting value (table in
//             fuzz_firmware.cpp), 0x40..0xEF the template's value times 2^(kind - 0x98)
//             (integers: plus kind - 0x98), >= 0xF0 the 8 bytes (f64, or integer low bytes)
//   1 CFG_RAW proto::Configure::kSize bytes: a CONFIGURE payload as it is (virhc.host.protocol encodes them)
//   2 START   3 STOP   4 ESTOP   5 RESET   6 HELLO   7 GET_FAULTS   (no operands)
//   8 MEAS    ctl u8; [tick u32 if ctl & 2]; [time f64 if ctl & 4]; [q 4 x f64 if ctl & 8,
//             else pert u8: q = (xm, ym) of the last TELEMETRY estimate, xm offset by
//             (pert - 128) * 1 mm, and (xr, r) of the last COMMAND target]; flags = ctl & 1
//             (valid). Automatic tick = ticks since START, time = tick / rate_hz.
//   9 REFPT   ctl u8; [time, xm, ym 3 x f64 if ctl & 1, else the next point of a small circle]
//  10 WAIT    ms u16: the link stays silent this long (polls advance the clock: the watchdog)
//  11 RAW     len u8, len bytes: written to the link as they are, then a 0x00 delimiter
//  12 FRAME   version u8, type u8, len u16 (% (kMaxPayload + 1)), len bytes: a frame with a good CRC
//  13 CHUNK   u8: read() hands out 1 + u8 bytes per call from now on
//  14 CLOCK   u8: call_us = 20 + 8*u8 from now on
//  15 BATCH   u8: the next 1 + (u8 & 7) messages are queued without letting the firmware
//             run in between (it reads ahead: an ESTOP in the batch preempts the others)
//
// Costs are bounded so that one input stays fast: at most kMaxMeasurements MEASUREMENTs,
// kMaxStarts STARTs, kMaxConfigures CONFIGUREs; a horizon in (kFuzzMaxHorizon, capacity]
// becomes 1 + horizon % kFuzzMaxHorizon, and a full-horizon plan of (kFuzzMaxPlan,
// capacity] steps gets its duration cut to 1 + steps % kFuzzMaxPlan steps (values that the
// firmware refuses are kept as they are: refusing is cheap).
#pragma once

#include <cstddef>

namespace fuzz_program {
constexpr int kNumOps = 16;
constexpr int kNumTemplates = 8;
constexpr int kNumSlots = 50;
constexpr int kMaxMeasurements = 20;
constexpr int kMaxStarts = 3;
constexpr int kMaxConfigures = 6;
constexpr int kMaxOps = 96;
constexpr int kFuzzMaxHorizon = 12;
constexpr int kFuzzMaxPlan = 30;
}  // namespace fuzz_program
