// fuzz_firmware: the whole firmware loop (runtime/firmware/firmware.cpp: init / poll) on a
// fake HAL (fake_hal.cpp), driven by a program of host messages (program.hpp) that the
// harness encodes into valid frames.
//
// Checked on every byte the firmware writes:
//  * every frame decodes (COBS, CRC, length) as a device -> host message of protocol
//    proto::kVersion; INFO reports this build (version, dims, capacities, workspace);
//  * every COMMAND: velocity and target finite; target within [xr_min, xr_max] x
//    [r_min, r_max] and |velocity| within v_xr_max, v_r_max of the CONFIGURE the firmware
//    accepted last (the defaults before any); velocity zero unless the mode byte is RUN;
//  * outside RUN the target is the valid measurement clamped to the limits; in RUN the
//    velocity never drives further beyond a position limit than the measurement or the
//    estimate (TELEMETRY) already is (protocol.md section 9);
//  * every CONFIGURE and GET_FAULTS the firmware received is answered exactly once (the
//    harness decodes the bytes the firmware reads with its own FrameDecoder to know which
//    CONFIGURE an ACK accepts), and FAULTS' link counters are that decoder's;
//  * refusals (protocol.md section 9): a CONFIGURE that proto::validate() refuses is never
//    ACKed; its ERROR is bad_mode, or bad_value naming validate()'s field (the first in wire
//    order); other CONFIGURE refusals (relations, capacity) name a CONFIGURE field index. A
//    MEASUREMENT or REFERENCE_POINT that validate() refuses (MEASUREMENT: reserved flag bits)
//    gets ERROR bad_value with validate()'s field index within that message, in order; a
//    refused MEASUREMENT is then handled as a sample flagged missing: the next frame after
//    its ERROR (LOGs aside) is its COMMAND (same seq and tick, not the watchdog's), checked
//    like every other COMMAND, and in RUN its TELEMETRY has measurement_status 1 (missing);
//  * after an ESTOP has been read, no COMMAND in RUN and no STARTED until it is acknowledged
//    (FUZZ_NO_ESTOP_ORDER=1 skips this; FUZZ_SMALL_TICKS=1 keeps tick jumps small and drops
//    MEASUREMENTs of FRAME ops: both only to look past an open defect);
//  * no crash, no out-of-bounds access, no undefined behaviour (ASan, UBSan).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>

#include "check.hpp"
#include "fake_hal.hpp"
#include "config_message.hpp"
#include "model.hpp"
#include "firmware.hpp"
#include "program.hpp"
#include "protocol/frame.hpp"
#include "messages.hpp"

using namespace virhc;
using namespace fuzz_program;
using proto::ErrorCode;
using proto::MsgType;

namespace {

// --- the CONFIGURE templates --------------------------------------------------------------
proto::Configure base_configure() {
  proto::Configure c{};
  c.controller = 2;
  c.flags = 0;
  c.horizon = 5;
  c.max_iterations = 0;
  c.rate_hz = 10.0;
  c.budget_us = 0;
  c.tolerance = 1e-6;
  c.duration_s = 1.5;
  const double q[8] = {100.0, 100.0, 0.1, 0.1, 0.01, 0.01, 0.1, 0.1};
  for (int i = 0; i < 8; ++i) c.q_diag[i] = c.p_diag[i] = q[i];
  c.r_diag[0] = c.r_diag[1] = 0.1;
  // Limits and the built-in reference: the model's (ControllerConfig's defaults).
  const proto::Configure model = virhc::to_message(virhc::ControllerConfig{});
  std::memcpy(c.limits, model.limits, sizeof c.limits);
  std::memcpy(c.reference, model.reference, sizeof c.reference);
  const double ms[4] = {3e-3, 3e-3, 1e-3, 1e-3};
  std::memcpy(c.meas_std, ms, sizeof ms);
  const double ps[8] = {1e-3, 1e-3, 1e-3, 1e-3, 5e-3, 5e-3, 1e-2, 1e-2};
  std::memcpy(c.proc_std, ps, sizeof ps);
  c.watchdog_s = 1.0;
  const virhc::ModelParams params = virhc::default_params().tail<virhc::kNprm - 1>();  // the model's own
  for (std::size_t i = 0; i < proto::kNp; ++i) c.params[i] = params[static_cast<Eigen::Index>(i)];
  return c;
}

proto::Configure make_template(int t) {
  proto::Configure c = base_configure();
  switch (t % kNumTemplates) {
    case 0: c.controller = 0; break;                                        // ik
    case 1: c.controller = 1; break;                                        // lqr
    case 2: c.controller = 2; c.horizon = 4; break;                         // rhc
    case 3: c.controller = 3; c.duration_s = 1.5; break;                    // full_ff, 15 steps
    case 4: c.controller = 4; c.duration_s = 1.5; break;                    // full_fb, 15 steps
    case 5: c.controller = 2; c.flags = 1; c.horizon = 6; c.max_iterations = 3; c.rate_hz = 20.0; break;
    case 6: c.controller = 2; c.flags = 2; c.horizon = 3; c.budget_us = 20000; break;  // streamed
    default: c.controller = 4; c.flags = 2; c.rate_hz = 20.0; c.duration_s = 1.0; break;  // 20 steps
  }
  return c;
}

// Patchable slots: the scalars, then every array entry, in wire order (program.hpp).
// The value: kind < 0x40 one of the interesting values below; 0x40..0xEF the template's
// value times 2^(kind - 0x98) (or plus that many units for the integers); 0xF0.. the next
// 8 bytes as they are (f64, or the low bytes for integer slots).
constexpr double kInteresting[] = {
    0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-300, 4.9e-324, 1e-12, 1e-9, 1e-3, 0.1, 5.0, 10.0, 60.0, 1e3,
    1e6, 1e154, 1.35e154, 1.4e154, 1e200, 1e300, 1.7976931348623157e308, INFINITY, -INFINITY, NAN,
    -5.0, -10.0, 3600.0, 200.0, 1e-6, 0.25};
constexpr std::uint32_t kInterestingInt[] = {0, 1, 2, 3, 4, 5, 7, 8, 15, 16, 17, 31, 32, 100, 255, 256,
                                             319, 320, 321, 1000, 4095, 65535, 65536, 100000, 1000000,
                                             0x7fffffff, 0x80000000u, 0xffffffffu, 6, 9, 12, 64};

void patch(proto::Configure* c, int slot, std::uint8_t kind, const std::uint8_t raw[8]) {
  slot %= kNumSlots;
  double* d = nullptr;
  std::uint64_t cur = 0;
  if (slot == 0) cur = c->controller;
  else if (slot == 1) cur = c->flags;
  else if (slot == 2) cur = c->horizon;
  else if (slot == 3) cur = c->max_iterations;
  else if (slot == 4) d = &c->rate_hz;
  else if (slot == 5) cur = c->budget_us;
  else if (slot == 6) d = &c->tolerance;
  else if (slot == 7) d = &c->duration_s;
  else {
    int k = slot - 8;
    struct Arr { double* p; int n; } arrs[] = {
        {c->q_diag, 8}, {c->r_diag, 2}, {c->p_diag, 8}, {c->limits, 6}, {c->reference, 5},
        {c->meas_std, 4}, {c->proc_std, 8}, {&c->watchdog_s, 1}};
    for (const Arr& a : arrs) {
      if (k < a.n) { d = a.p + k; break; }
      k -= a.n;
    }
  }
  if (d) {
    if (kind < 0x40) *d = kInteresting[kind % (sizeof kInteresting / sizeof kInteresting[0])];
    else if (kind < 0xF0) *d = std::ldexp(*d, static_cast<int>(kind) - 0x98);
    else std::memcpy(d, raw, 8);
    return;
  }
  std::uint64_t v;
  if (kind < 0x40) v = kInterestingInt[kind % (sizeof kInterestingInt / sizeof kInterestingInt[0])];
  else if (kind < 0xF0) v = cur + static_cast<std::uint64_t>(static_cast<std::int64_t>(kind) - 0x98);
  else std::memcpy(&v, raw, 8);
  if (slot == 0) c->controller = static_cast<std::uint8_t>(v);
  else if (slot == 1) c->flags = static_cast<std::uint8_t>(v);
  else if (slot == 2) c->horizon = static_cast<std::uint16_t>(v);
  else if (slot == 3) c->max_iterations = static_cast<std::uint16_t>(v);
  else c->budget_us = static_cast<std::uint32_t>(v);
}

// Keep one input fast: long RHC windows and long full-horizon plans are shortened.
void bound_cost(proto::Configure* c) {
  constexpr int cap = 320;  // VIRHC_MAX_HORIZON's default; larger values are refused anyway
  if (c->horizon > kFuzzMaxHorizon && c->horizon <= cap)
    c->horizon = static_cast<std::uint16_t>(1 + c->horizon % kFuzzMaxHorizon);
  if (std::isfinite(c->rate_hz) && c->rate_hz >= 1.0 && c->rate_hz <= 200.0 && std::isfinite(c->duration_s) &&
      c->duration_s > 0.0 && c->duration_s <= 3600.0) {
    const long steps = std::lround(c->duration_s * c->rate_hz);
    if (steps > kFuzzMaxPlan && steps <= cap) c->duration_s = static_cast<double>(1 + steps % kFuzzMaxPlan) / c->rate_hz;
  }
}

// --- the checker ---------------------------------------------------------------------------
struct Accepted {
  double limits[6] = {-1.0, 1.0, 0.3, 1.5, 3.0, 2.0};  // ControllerConfig's defaults
  double rate_hz = 10.0;
};

struct PendingConfigure {
  bool decodable;
  bool valid;                 // proto::validate() accepted it
  proto::Refusal why;         // ... or why not
  proto::Configure msg;
};

// A MEASUREMENT or REFERENCE_POINT the firmware read that validate() refuses.
struct PendingRefusal {
  MsgType type;
  std::uint8_t seq;
  std::uint8_t field;
};

constexpr std::uint8_t code(ErrorCode c) { return static_cast<std::uint8_t>(c); }
constexpr std::uint8_t type_byte(MsgType t) { return static_cast<std::uint8_t>(t); }

struct Checker {
  bool trace = std::getenv("FUZZ_TRACE") != nullptr;  // FUZZ_TRACE=1: print what the firmware says
  // FUZZ_NO_ESTOP_ORDER=1: skip the read-ahead ESTOP checks (to look past an open defect there).
  bool estop_order = std::getenv("FUZZ_NO_ESTOP_ORDER") == nullptr;
  proto::FrameDecoder in;   // what the firmware reads, decoded again
  proto::FrameDecoder out;  // what the firmware writes
  static constexpr int kFifo = 64;
  PendingConfigure fifo[kFifo];
  int fifo_head = 0, fifo_size = 0;
  Accepted accepted;
  double last_target[2] = {0.0, 1.0};
  double last_payload[2] = {0.0, 0.0};  // (xm, ym) of the last TELEMETRY estimate
  std::uint32_t commands = 0;
  struct SeenMeasurement {
    bool present = false;
    bool valid_finite = false;
    bool refused = false;  // reserved flag bits: ERROR, then handled as missing
    std::uint32_t tick = 0;
    double xr = 0.0, r = 0.0;
  };
  SeenMeasurement meas_by_seq[256];   // MEASUREMENTs the firmware read, not yet answered
  struct SentCommand {
    bool present = false;
    proto::Command cmd{};
    double limits[6] = {};
  };
  SentCommand cmd_by_seq[256];        // RUN COMMANDs waiting for their TELEMETRY
  int refused_awaiting_command = -1;  // seq of a refused MEASUREMENT whose ERROR came, not yet its COMMAND
  bool missing_telemetry[256] = {};   // RUN COMMANDs of refused MEASUREMENTs: TELEMETRY must say missing
  proto::LinkCounters faults_fifo[kFifo];  // the link counters when each GET_FAULTS was read
  int faults_head = 0, faults_size = 0;
  PendingRefusal refusals[kFifo];     // validate() refusals not yet answered, in order
  int refusals_head = 0, refusals_size = 0;
  std::uint32_t estops_read = 0;  // valid ESTOP frames the firmware has read
  std::uint32_t estops_acked = 0; // ... and acknowledged
  std::uint64_t frames_out = 0;

  void on_input(const std::uint8_t* b, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      if (!in.push(b[i])) continue;
      const proto::Packet& p = in.packet();
      if (p.type == MsgType::Estop && p.version == proto::kVersion && p.len == 0) ++estops_read;
      if (p.type == MsgType::GetFaults && p.version == proto::kVersion && p.len == 0) {
        FUZZ_CHECK(faults_size < kFifo, "more than %d GET_FAULTS without a reply", kFifo);
        faults_fifo[(faults_head + faults_size++) % kFifo] = in.counters();
      }
      proto::Measurement m;
      proto::ReferencePoint rp;
      proto::Refusal why;
      if (p.type == MsgType::ReferencePoint && p.version == proto::kVersion && proto::decode(p.payload, p.len, &rp) &&
          !proto::validate(rp, &why))
        expect_refusal(p, why);
      if (p.type == MsgType::Measurement && p.version == proto::kVersion && proto::decode(p.payload, p.len, &m)) {
        SeenMeasurement& s = meas_by_seq[p.seq];
        s.refused = !proto::validate(m, &why);
        if (s.refused) expect_refusal(p, why);  // its ERROR, then its COMMAND as for a missing sample
        s.present = true;
        s.tick = m.tick;
        s.valid_finite = !s.refused && (m.flags & proto::kMeasValid) && std::isfinite(m.q[0]) &&
                         std::isfinite(m.q[1]) && std::isfinite(m.q[2]) && std::isfinite(m.q[3]);
        s.xr = m.q[2];
        s.r = m.q[3];
      }
      if (p.type != MsgType::Configure) continue;
      FUZZ_CHECK(fifo_size < kFifo, "more than %d CONFIGUREs without a reply", kFifo);
      PendingConfigure& pc = fifo[(fifo_head + fifo_size++) % kFifo];
      pc.decodable = p.version == proto::kVersion && proto::decode(p.payload, p.len, &pc.msg);
      pc.why = proto::Refusal{};
      pc.valid = pc.decodable && proto::validate(pc.msg, &pc.why);
    }
  }

  void expect_refusal(const proto::Packet& p, const proto::Refusal& why) {
    FUZZ_CHECK(refusals_size < kFifo, "more than %d refused requests without an ERROR", kFifo);
    refusals[(refusals_head + refusals_size++) % kFifo] = PendingRefusal{p.type, p.seq, why.field};
  }

  const PendingRefusal* next_refusal() const { return refusals_size > 0 ? &refusals[refusals_head] : nullptr; }

  // An ERROR for a MEASUREMENT or REFERENCE_POINT: the next refusal validate() predicted, or
  // (REFERENCE_POINT only) a point not later than the last (bad_value, field time).
  void on_request_error(const proto::Error& e) {
    const PendingRefusal* r = next_refusal();
    if (r && type_byte(r->type) == e.request_type && r->seq == e.request_seq) {
      FUZZ_CHECK(e.code == code(ErrorCode::BadValue) && e.field == r->field,
                 "ERROR %s field %u for a %s that validate() refuses at field %u",
                 proto::to_string(static_cast<ErrorCode>(e.code)), e.field, proto::to_string(r->type), r->field);
      if (r->type == MsgType::Measurement) refused_awaiting_command = r->seq;  // its COMMAND comes next
      refusals_head = (refusals_head + 1) % kFifo;
      --refusals_size;
      return;
    }
    if (e.code != code(ErrorCode::BadValue) && e.code != code(ErrorCode::OverCapacity)) return;
    FUZZ_CHECK(e.request_type == type_byte(MsgType::ReferencePoint) &&
                   e.field == static_cast<std::uint8_t>(proto::ReferencePointField::Time),
               "ERROR %s field %u for a 0x%02x seq %u that validate() accepts",
               proto::to_string(static_cast<ErrorCode>(e.code)), e.field, e.request_type, e.request_seq);
  }

  PendingConfigure pop_configure(const char* why) {
    FUZZ_CHECK(fifo_size > 0, "%s for a CONFIGURE that was never received", why);
    PendingConfigure pc = fifo[fifo_head];
    fifo_head = (fifo_head + 1) % kFifo;
    --fifo_size;
    return pc;
  }

  void trace_packet(const proto::Packet& p) const {
    std::fprintf(stderr, "  <- %s seq %u len %zu", proto::to_string(p.type), p.seq, p.len);
    if (p.type == MsgType::Command) {
      proto::Command m;
      if (proto::decode(p.payload, p.len, &m))
        std::fprintf(stderr, ": tick %u mode %u flags %u v (%.6g, %.6g) target (%.6g, %.6g)", m.tick, m.mode,
                     m.flags, m.velocity[0], m.velocity[1], m.target[0], m.target[1]);
    } else if (p.type == MsgType::Error) {
      proto::Error m;
      if (proto::decode(p.payload, p.len, &m))
        std::fprintf(stderr, ": %s for 0x%02x field %u: %s", proto::to_string(static_cast<ErrorCode>(m.code)),
                     static_cast<unsigned>(m.request_type), m.field, m.message);
    } else if (p.type == MsgType::Started) {
      proto::Started m;
      if (proto::decode(p.payload, p.len, &m))
        std::fprintf(stderr, ": controller %u status %u iterations %u cost %.6g", m.controller, m.status,
                     m.iterations, m.cost);
    } else if (p.type == MsgType::Telemetry) {
      proto::Telemetry m;
      if (proto::decode(p.payload, p.len, &m))
        std::fprintf(stderr, ": tick %u solver %u meas %u iterations %u compute %u us", m.tick, m.solver_status,
                     m.measurement_status, m.iterations, m.compute_us);
    }
    std::fprintf(stderr, "\n");
  }

  void check_command(const proto::Command& c, std::uint8_t seq) {
    ++commands;
    const PendingRefusal* r = next_refusal();
    if (!(c.flags & proto::kCmdWatchdog))
      FUZZ_CHECK(!(r && r->type == MsgType::Measurement && r->seq == seq),
                 "COMMAND tick %u for a refused MEASUREMENT (seq %u) before its ERROR", c.tick, seq);
    if (refused_awaiting_command >= 0) {
      FUZZ_CHECK(!(c.flags & proto::kCmdWatchdog) && seq == refused_awaiting_command,
                 "COMMAND seq %u flags %u where the COMMAND of the refused MEASUREMENT seq %d was due", seq,
                 c.flags, refused_awaiting_command);
      const SeenMeasurement& sm = meas_by_seq[seq];
      FUZZ_CHECK(sm.present && sm.refused && c.tick == sm.tick,
                 "COMMAND tick %u for the refused MEASUREMENT seq %u of tick %u", c.tick, seq, sm.tick);
      refused_awaiting_command = -1;
      if (c.mode == static_cast<std::uint8_t>(proto::Mode::Run)) missing_telemetry[seq] = true;
    }
    const double* l = accepted.limits;
    const char* fmt = "COMMAND tick %u mode %u flags %u velocity (%.17g, %.17g) target (%.17g, %.17g); limits xr [%g, %g] "
                      "r [%g, %g] v [%g, %g]";
#define CMD_ARGS                                                                                     \
  c.tick, c.mode, c.flags, c.velocity[0], c.velocity[1], c.target[0], c.target[1], l[0], l[1], l[2], l[3], l[4], \
      l[5]
    FUZZ_CHECK(std::isfinite(c.velocity[0]) && std::isfinite(c.velocity[1]), fmt, CMD_ARGS);
    FUZZ_CHECK(std::isfinite(c.target[0]) && std::isfinite(c.target[1]), fmt, CMD_ARGS);
    FUZZ_CHECK(c.mode <= 3, fmt, CMD_ARGS);
    // An ESTOP acts as soon as the firmware has read it (protocol.md section 9), before the
    // requests read ahead of it are handled: no COMMAND in RUN until it is acknowledged.
    if (estop_order && estops_read > estops_acked)
      FUZZ_CHECK(c.mode != static_cast<std::uint8_t>(proto::Mode::Run), "ESTOP read but not obeyed: %s",
                 "COMMAND in RUN");
    if (c.mode != static_cast<std::uint8_t>(proto::Mode::Run))
      FUZZ_CHECK(c.velocity[0] == 0.0 && c.velocity[1] == 0.0, fmt, CMD_ARGS);
    FUZZ_CHECK(std::fabs(c.velocity[0]) <= l[4] && std::fabs(c.velocity[1]) <= l[5], fmt, CMD_ARGS);
    auto within = [](double v, double lo, double hi) {
      const double eps = 1e-9 * (1.0 + std::fabs(lo) + std::fabs(hi));
      return v >= lo - eps && v <= hi + eps;
    };
    FUZZ_CHECK(within(c.target[0], l[0], l[1]) && within(c.target[1], l[2], l[3]), fmt, CMD_ARGS);
    // The reply to a MEASUREMENT (protocol.md section 9): outside RUN the target is the
    // measured position clamped to the limits; in RUN the velocity never drives the robot
    // or the winch further beyond a position limit, judged from the measurement (here)
    // and from the estimate (checked when the TELEMETRY of this tick arrives).
    SeenMeasurement& sm = meas_by_seq[seq];
    if (sm.present && !(c.flags & proto::kCmdWatchdog)) {
      sm.present = false;
      const bool run = c.mode == static_cast<std::uint8_t>(proto::Mode::Run);
      if (!run && c.flags == 0 && sm.valid_finite) {
        const double xr = sm.xr < l[0] ? l[0] : (sm.xr > l[1] ? l[1] : sm.xr);
        const double rr = sm.r < l[2] ? l[2] : (sm.r > l[3] ? l[3] : sm.r);
        FUZZ_CHECK(c.target[0] == xr && c.target[1] == rr, "outside RUN the target must be the measurement (%.17g, %.17g) "
                   "clamped to the limits: %s", sm.xr, sm.r, "see the COMMAND above");
      }
      if (run && sm.valid_finite) {
        FUZZ_CHECK(!(sm.xr > l[1] && c.velocity[0] > 0.0) && !(sm.xr < l[0] && c.velocity[0] < 0.0) &&
                       !(sm.r > l[3] && c.velocity[1] > 0.0) && !(sm.r < l[2] && c.velocity[1] < 0.0),
                   "velocity drives further beyond a limit than the measurement (xr %.17g, r %.17g): " "%s", sm.xr,
                   sm.r, "COMMAND above");
      }
      if (run && !(c.flags & proto::kCmdSafe)) {
        SentCommand& sc = cmd_by_seq[seq];
        sc.present = true;
        sc.cmd = c;
        std::memcpy(sc.limits, l, sizeof sc.limits);
      }
    }
#undef CMD_ARGS
    last_target[0] = c.target[0];
    last_target[1] = c.target[1];
  }

  void on_output(const std::uint8_t* b, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      const bool got = out.push(b[i]);
      const proto::LinkCounters& k = out.counters();
      FUZZ_CHECK(k.cobs_errors + k.crc_errors + k.short_frames + k.oversize_frames == 0,
                 "the firmware wrote a bad frame (cobs %u crc %u short %u oversize %u)", k.cobs_errors,
                 k.crc_errors, k.short_frames, k.oversize_frames);
      if (got) on_packet(out.packet());
    }
  }

  void on_packet(const proto::Packet& p) {
    ++frames_out;
    if (trace) trace_packet(p);
    FUZZ_CHECK(p.version == proto::kVersion, "outgoing frame with version %u", p.version);
    // A refused MEASUREMENT's ERROR is followed at once by its COMMAND (protocol.md section 9).
    if (refused_awaiting_command >= 0)
      FUZZ_CHECK(p.type == MsgType::Command || p.type == MsgType::Log,
                 "%s seq %u where the COMMAND of the refused MEASUREMENT seq %d was due", proto::to_string(p.type),
                 p.seq, refused_awaiting_command);
    const unsigned type = static_cast<unsigned>(p.type);
    bool ok = false;
    switch (p.type) {
      case MsgType::Ack: {
        proto::Ack m;
        ok = proto::decode(p.payload, p.len, &m);
        if (ok && m.acked_type == type_byte(MsgType::Estop)) {
          FUZZ_CHECK(estops_acked < estops_read, "ACK for an ESTOP that was never read");
          ++estops_acked;
        }
        if (ok && m.acked_type == type_byte(MsgType::Configure)) {
          const PendingConfigure pc = pop_configure("ACK");
          FUZZ_CHECK(pc.decodable, "ACK for a CONFIGURE that does not decode");
          FUZZ_CHECK(pc.valid, "ACK for a CONFIGURE that validate() refuses at field %u (%s)", pc.why.field,
                     pc.why.message);
          std::memcpy(accepted.limits, pc.msg.limits, sizeof accepted.limits);
          accepted.rate_hz = pc.msg.rate_hz;
        }
        break;
      }
      case MsgType::Error: {
        proto::Error m;
        ok = proto::decode(p.payload, p.len, &m);
        if (ok && m.request_type == type_byte(MsgType::Configure)) {
          const PendingConfigure pc = pop_configure("ERROR");
          const bool value = m.code == code(ErrorCode::BadValue) || m.code == code(ErrorCode::OverCapacity);
          if (pc.decodable && !pc.valid)  // the generated ranges come first, then the relations
            FUZZ_CHECK(m.code == code(ErrorCode::BadMode) ||
                           (m.code == code(ErrorCode::BadValue) && m.field == pc.why.field),
                       "ERROR %s field %u for a CONFIGURE that validate() refuses at field %u (%s)",
                       proto::to_string(static_cast<ErrorCode>(m.code)), m.field, pc.why.field, pc.why.message);
          if (value)
            FUZZ_CHECK(m.field < proto::Configure::kFieldCount, "CONFIGURE ERROR names field %u", m.field);
        }
        if (ok && (m.request_type == type_byte(MsgType::Measurement) ||
                   m.request_type == type_byte(MsgType::ReferencePoint)))
          on_request_error(m);
        break;
      }
      case MsgType::Command: {
        proto::Command m;
        ok = proto::decode(p.payload, p.len, &m);
        if (ok) check_command(m, p.seq);
        break;
      }
      case MsgType::Info: {
        proto::Info m;
        ok = proto::decode(p.payload, p.len, &m);
        FUZZ_CHECK(!ok || (m.protocol_version == proto::kVersion && m.nq == proto::kNq && m.nx == proto::kNx &&
                           m.nu == proto::kNu && m.horizon_capacity > 0 && m.reference_capacity > 0 &&
                           std::isfinite(m.workspace_m) && m.workspace_m > 0.0 &&
                           std::isfinite(m.plausible_margin_m) && m.plausible_margin_m >= 0.0),
                   "INFO version %u dims %u/%u/%u capacities %u/%u workspace %g margin %g", m.protocol_version,
                   m.nq, m.nx, m.nu, m.horizon_capacity, m.reference_capacity, m.workspace_m,
                   m.plausible_margin_m);
        break;
      }
      case MsgType::Started: {
        proto::Started m;
        ok = proto::decode(p.payload, p.len, &m);
        FUZZ_CHECK(!estop_order || estops_read == estops_acked, "STARTED while an ESTOP was read but not handled");
        break;
      }
      case MsgType::Telemetry: {
        proto::Telemetry m;
        ok = proto::decode(p.payload, p.len, &m);
        if (ok && missing_telemetry[p.seq]) {
          missing_telemetry[p.seq] = false;
          FUZZ_CHECK(m.measurement_status == static_cast<std::uint8_t>(proto::MeasurementStatus::Missing),
                     "TELEMETRY tick %u of a refused MEASUREMENT: measurement_status %u, "
                     "expected 1 (missing)", m.tick, m.measurement_status);
        }
        SentCommand& sc = cmd_by_seq[p.seq];
        if (ok && sc.present) {
          sc.present = false;
          const double* l = sc.limits;
          const double xr = m.estimate[2], rr = m.estimate[3];
          const proto::Command& c = sc.cmd;
          FUZZ_CHECK(!(xr > l[1] && c.velocity[0] > 0.0) && !(xr < l[0] && c.velocity[0] < 0.0) &&
                         !(rr > l[3] && c.velocity[1] > 0.0) && !(rr < l[2] && c.velocity[1] < 0.0),
                     "COMMAND tick %u velocity (%.17g, %.17g) drives further beyond a limit than the estimate "
                     "(xr %.17g, r %.17g); limits xr [%g, %g] r [%g, %g]",
                     c.tick, c.velocity[0], c.velocity[1], xr, rr, l[0], l[1], l[2], l[3]);
        }
        if (ok && std::isfinite(m.estimate[0]) && std::isfinite(m.estimate[1])) {
          last_payload[0] = m.estimate[0];
          last_payload[1] = m.estimate[1];
        }
        break;
      }
      case MsgType::Faults: {
        // The firmware's link counters are those of a decoder that saw the same bytes up
        // to the GET_FAULTS: no byte lost or counted twice (protocol.md section 4).
        proto::Faults m;
        ok = proto::decode(p.payload, p.len, &m);
        FUZZ_CHECK(faults_size > 0, "FAULTS without a GET_FAULTS");
        const proto::LinkCounters& w = faults_fifo[faults_head];
        faults_head = (faults_head + 1) % kFifo;
        --faults_size;
        FUZZ_CHECK(!ok || (m.frames_ok == w.frames_ok && m.cobs_errors == w.cobs_errors && m.crc_errors == w.crc_errors &&
                           m.short_frames == w.short_frames && m.oversize_frames == w.oversize_frames),
                   "FAULTS link counters ok %u cobs %u crc %u short %u oversize %u, the bytes sent give %u %u %u %u %u",
                   m.frames_ok, m.cobs_errors, m.crc_errors, m.short_frames, m.oversize_frames, w.frames_ok,
                   w.cobs_errors, w.crc_errors, w.short_frames, w.oversize_frames);
        break;
      }
      case MsgType::Log: { proto::Log m; ok = proto::decode(p.payload, p.len, &m); break; }
      default:
        FUZZ_CHECK(false, "outgoing frame of type 0x%02x", type);
    }
    FUZZ_CHECK(ok, "outgoing frame of type 0x%02x with %zu payload bytes does not decode", type, p.len);
  }
};

const bool g_small_ticks = std::getenv("FUZZ_SMALL_TICKS") != nullptr;
Checker* g_checker = nullptr;  // placement-constructed per input (about 60 KiB, static storage)
alignas(Checker) unsigned char g_checker_storage[sizeof(Checker)];

void input_observer(const std::uint8_t* b, std::size_t n, void*) { g_checker->on_input(b, n); }
void output_sink(const std::uint8_t* b, std::size_t n, void*) { g_checker->on_output(b, n); }

// --- the program -------------------------------------------------------------------------
struct Reader {
  const std::uint8_t* p;
  std::size_t n;
  bool eof = false;
  std::uint8_t u8() {
    if (n == 0) {
      eof = true;
      return 0;
    }
    --n;
    return *p++;
  }
  void bytes(std::uint8_t* out, std::size_t k) {
    for (std::size_t i = 0; i < k; ++i) out[i] = u8();
  }
  std::uint16_t u16() { const std::uint16_t lo = u8(); return static_cast<std::uint16_t>(lo | (u8() << 8)); }
  std::uint32_t u32() { std::uint8_t b[4]; bytes(b, 4); std::uint32_t v; std::memcpy(&v, b, 4); return v; }
  double f64() { std::uint8_t b[8]; bytes(b, 8); double v; std::memcpy(&v, b, 8); return v; }
};

struct Session {
  std::uint8_t seq = 1;
  std::uint32_t tick = 0;
  double ref_t = 0.0;
  int batch = 0;  // messages still to be queued before the firmware runs (op 15)

  void drain() {
    // poll() until the firmware has read everything, then once more (watchdog).
    int guard = 0;
    while (fake_hal::pending() > 0 && guard++ < 100000) firmware::poll(1000);
    firmware::poll(1000);
  }

  void emit(const std::uint8_t* frame, std::size_t n) {
    if (n == 0 || !fake_hal::feed(frame, n)) return;
    if (g_checker->trace) {
      std::fprintf(stderr, "-> ");
      for (std::size_t i = 0; i < n; ++i) std::fprintf(stderr, "%02x", frame[i]);
      std::fprintf(stderr, "\n");
    }
    if (batch > 0) {
      --batch;
      return;
    }
    drain();
  }

  template <class T>
  void send(const T& msg) {
    std::uint8_t frame[proto::kMaxFrame];
    emit(frame, proto::encode_message(msg, seq++, frame, sizeof frame));
  }

  void send_raw_frame(std::uint8_t version, std::uint8_t type, const std::uint8_t* payload, std::size_t len) {
    std::uint8_t frame[proto::kMaxFrame];
    emit(frame, proto::encode_frame_version(version, static_cast<MsgType>(type), seq++, payload, len, frame,
                                            sizeof frame));
  }
};

void run_program(Reader& r) {
  fake_hal::Settings s;
  s.call_us = 20u + 8u * r.u8();
  s.byte_us = r.u8() & 0x7fu;
  s.chunk = 1u + r.u8();
  fake_hal::set_settings(s);
  Session ses;
  int measurements = 0, starts = 0, configures = 0;
  for (int op = 0; op < kMaxOps && !r.eof && r.n > 0; ++op) {
    const int code = r.u8() % kNumOps;
    switch (code) {
      case 0:
      case 1: {
        proto::Configure c{};
        if (code == 0) {
          c = make_template(r.u8());
          const int npatch = r.u8() & 3;
          for (int i = 0; i < npatch; ++i) {
            const int slot = r.u8();
            const std::uint8_t kind = r.u8();
            std::uint8_t raw[8] = {};
            if (kind >= 0xF0) r.bytes(raw, 8);
            patch(&c, slot, kind, raw);
          }
        } else {
          std::uint8_t payload[proto::Configure::kSize];
          r.bytes(payload, sizeof payload);
          if (!proto::decode(payload, sizeof payload, &c)) break;
        }
        if (r.eof || ++configures > kMaxConfigures) break;
        bound_cost(&c);
        ses.send(c);
        break;
      }
      case 2:
        if (++starts > kMaxStarts) break;
        ses.tick = 0;
        ses.send(proto::Start{});
        break;
      case 3: ses.send(proto::Stop{}); break;
      case 4: ses.send(proto::Estop{}); break;
      case 5: ses.send(proto::Reset{}); break;
      case 6: ses.send(proto::Hello{}); break;
      case 7: ses.send(proto::GetFaults{}); break;
      case 8: {
        const std::uint8_t ctl = r.u8();
        proto::Measurement m{};
        m.flags = ctl & 1;
        m.tick = (ctl & 2) ? r.u32() : ses.tick;
        // FUZZ_SMALL_TICKS=1: explicit ticks at most 1023 ahead of the automatic one (to look
        // past an open defect with tick jumps).
        if ((ctl & 2) && g_small_ticks) m.tick = ses.tick + (m.tick & 0x3ffu);
        const double rate = g_checker->accepted.rate_hz;
        m.time = (ctl & 4) ? r.f64() : static_cast<double>(ses.tick) / rate;
        if (ctl & 8) {
          for (double& q : m.q) q = r.f64();
        } else {
          const double d = (static_cast<int>(r.u8()) - 128) * 1e-3;
          // Where the firmware believes the payload is, and the robot and winch where it
          // commanded them: plausible enough that most samples are fused.
          m.q[0] = g_checker->last_payload[0] + d;
          m.q[1] = g_checker->last_payload[1];
          m.q[2] = g_checker->last_target[0];
          m.q[3] = g_checker->last_target[1];
        }
        if (r.eof || ++measurements > kMaxMeasurements) break;
        ++ses.tick;
        ses.send(m);
        break;
      }
      case 9: {
        const std::uint8_t ctl = r.u8();
        proto::ReferencePoint p{};
        if (ctl & 1) {
          p.time = r.f64();
          p.y[0] = r.f64();
          p.y[1] = r.f64();
        } else {
          ses.ref_t += 0.1 * (1 + (ctl >> 4));
          p.time = ses.ref_t;
          p.y[0] = 0.3 * std::cos(ses.ref_t);
          p.y[1] = 0.1 * std::sin(ses.ref_t);
        }
        if (!r.eof) ses.send(p);
        break;
      }
      case 10: {
        std::uint32_t remaining = 1000u * r.u16();
        while (remaining > 0) {
          const std::uint32_t step = remaining < 20000 ? remaining : 20000;
          firmware::poll(step);
          remaining -= step;
        }
        break;
      }
      case 11: {
        std::uint8_t buf[257];
        const std::size_t len = r.u8();
        r.bytes(buf, len);
        buf[len] = 0;
        ses.emit(buf, len + 1);
        break;
      }
      case 12: {
        const std::uint8_t version = r.u8();
        const std::uint8_t type = r.u8();
        const std::size_t len = r.u16() % (proto::kMaxPayload + 1);
        std::uint8_t payload[proto::kMaxPayload];
        r.bytes(payload, len);
        if (g_small_ticks && type == static_cast<std::uint8_t>(MsgType::Measurement)) break;
        ses.send_raw_frame(version, type, payload, len);
        break;
      }
      case 13: {
        fake_hal::Settings t = fake_hal::settings();
        t.chunk = 1u + r.u8();
        fake_hal::set_settings(t);
        break;
      }
      case 14: {
        fake_hal::Settings t = fake_hal::settings();
        t.call_us = 20u + 8u * r.u8();
        fake_hal::set_settings(t);
        break;
      }
      default:
        ses.batch = 1 + (r.u8() & 7);
        break;
    }
  }
  ses.batch = 0;
  ses.drain();
  // Let the watchdog have its say: a second of silence.
  for (int i = 0; i < 60; ++i) firmware::poll(20000);
  FUZZ_CHECK(g_checker->fifo_size == 0, "%d CONFIGUREs never answered", g_checker->fifo_size);
  FUZZ_CHECK(g_checker->faults_size == 0, "%d GET_FAULTS never answered", g_checker->faults_size);
  FUZZ_CHECK(g_checker->refusals_size == 0, "%d refused MEASUREMENT / REFERENCE_POINT without an ERROR",
             g_checker->refusals_size);
  FUZZ_CHECK(g_checker->refused_awaiting_command < 0, "the refused MEASUREMENT seq %d got its ERROR but no COMMAND",
             g_checker->refused_awaiting_command);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fake_hal::reset(1000000, fake_hal::Settings{});
  g_checker = new (g_checker_storage) Checker();
  fake_hal::set_input_observer(&input_observer, nullptr);
  fake_hal::set_output_sink(&output_sink, nullptr);
  firmware::init(firmware::Target::Host);
  Reader r{data, size};
  run_program(r);
  g_checker->~Checker();
  g_checker = nullptr;
  return 0;
}
