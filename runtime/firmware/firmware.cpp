#include "firmware.hpp"

#include <cstring>
#include <new>

#include "config_message.hpp"
#include "control_core.hpp"
#include "hal/hal.hpp"
#include "messages.hpp"
#include "wire.hpp"

namespace virhc::firmware {

namespace {

using proto::ErrorCode;
using proto::MsgType;

std::uint64_t hal_clock() { return hal::now_us(); }

// The core holds the optimizer's fixed-size arrays (a few hundred kB): static storage.
ControlCore g_core(&hal_clock);
proto::FrameDecoder g_decoder;
Target g_target = Target::Host;

struct LinkFaults {
  std::uint32_t version_errors = 0, unknown_type = 0, bad_length = 0, bad_value = 0, bad_mode = 0;
  std::uint32_t deadline_misses = 0;
  std::uint32_t input_gap_max_us = 0;  ///< longest look away from the input while busy
} g_faults;

// Every received byte enters through ingest(): into g_pending, which the main decoder
// consumes in order, and through g_lookahead, a second decoder over the same bytes that
// only watches for ESTOP. The optimizer asks preempt_now() every few stages, so an ESTOP
// that arrives during a long computation stops it at once instead of waiting behind it.
// While a request is handled the ring holds only bytes behind it, so an ESTOP queued behind
// even a longest frame is still read (and acted on) during that request: the ring holds a
// whole frame plus the ESTOP's (7 bytes), and about 1 KiB to spare.
constexpr std::uint32_t kPendingSize = 2048;  // power of two
static_assert((kPendingSize & (kPendingSize - 1)) == 0, "pending size must be a power of two");
static_assert(kPendingSize >= proto::kMaxFrame + proto::cobs_max_encoded(proto::kMinPacket) + 1,
              "an ESTOP behind a longest frame must fit the pending ring");
constexpr std::uint64_t kLookEveryUs = 100;  // how often a busy firmware reads its input
std::uint8_t g_pending[kPendingSize];
std::uint32_t g_pending_head = 0, g_pending_tail = 0;  // free-running indices
// It only looks for ESTOP, so it holds no longer frame (those it counts as oversize, and
// nobody reads its counters): a 2 KB decoder less.
proto::BasicFrameDecoder<proto::kMinPacket + proto::Estop::kSize> g_lookahead;
std::uint64_t g_last_look_us = 0;
// ESTOPs the look-ahead has acted on that the main decoder has not reached yet: requests
// queued before such an ESTOP (a RESET, a START) must not undo it when their turn comes.
std::uint32_t g_estops_ahead = 0;

bool is_estop(const proto::Packet& p) {
  return p.version == proto::kVersion && p.type == MsgType::Estop && p.len == proto::Estop::kSize;
}

void ingest(std::uint64_t now) {
  g_last_look_us = now;
  std::uint8_t chunk[256];
  for (;;) {
    const std::uint32_t space = kPendingSize - (g_pending_head - g_pending_tail);
    if (space == 0) return;  // the rest waits in the HAL until the main loop catches up
    const std::size_t n = hal::read(chunk, space < sizeof chunk ? space : sizeof chunk);
    if (n == 0) return;
    for (std::size_t i = 0; i < n; ++i) {
      g_pending[g_pending_head++ % kPendingSize] = chunk[i];
      if (g_lookahead.push(chunk[i]) && is_estop(g_lookahead.packet())) {
        g_core.estop();
        ++g_estops_ahead;
      }
    }
  }
}

void note_look(std::uint64_t now) {
  const std::uint64_t gap = now - g_last_look_us;
  const std::uint32_t gap32 = gap > 0xffffffffu ? 0xffffffffu : static_cast<std::uint32_t>(gap);
  if (gap32 > g_faults.input_gap_max_us) g_faults.input_gap_max_us = gap32;
}

bool preempt_now() {
  const std::uint64_t now = hal::now_us();
  if (now - g_last_look_us >= kLookEveryUs) {
    note_look(now);
    ingest(now);
  }
  return g_core.mode() == Mode::Estop;
}

// One transmit buffer for every message type (a static per instantiation of send<T> would
// cost a frame each): a frame is encoded and written before the next one is started. It
// holds the longest frame this model's firmware sends, not the protocol's longest.
constexpr std::size_t kMaxTxFrame = proto::cobs_max_encoded(proto::kMinPacket + proto::kMaxDevicePayload) + 1;
std::uint8_t g_tx_frame[kMaxTxFrame];

template <class T>
void send(const T& msg, std::uint8_t seq) {
  static_assert(proto::cobs_max_encoded(proto::kMinPacket + T::kMaxSize) + 1 <= kMaxTxFrame,
                "a reply must fit the transmit buffer");
  const std::size_t n = proto::encode_message(msg, seq, g_tx_frame, sizeof g_tx_frame);
  if (n) hal::write(g_tx_frame, n);
}

void send_error(const proto::Packet& p, ErrorCode code, std::uint8_t field, const char* text) {
  proto::Error e{};
  e.request_type = static_cast<std::uint8_t>(p.type);
  e.request_seq = p.seq;
  e.code = static_cast<std::uint8_t>(code);
  e.field = field;
  proto::copy_text(e.message, proto::Error::kMessageLen, text);
  send(e, p.seq);
}

// A request whose own fields are out of range (proto::validate said why).
void refuse_value(const proto::Packet& p, const proto::Refusal& why) {
  ++g_faults.bad_value;
  send_error(p, ErrorCode::BadValue, why.field, why.message);
}

void send_ack(const proto::Packet& p) { send(proto::Ack{static_cast<std::uint8_t>(p.type), p.seq}, p.seq); }

// INFO: what a host needs to talk to this build (the message sizes follow from the dims).
static_assert(proto::Info::kFieldCount == 21, "an INFO field was added: fill it in info()");
proto::Info info() {
  proto::Info i{};
  i.protocol_version = proto::kVersion;
  i.generator_version = static_cast<std::uint16_t>(VIRHC_GENERATOR_VERSION);
  proto::copy_text(i.model_name, proto::Info::kModelNameLen, VIRHC_MODEL_NAME);
  i.model_hash = VIRHC_MODEL_HASH_U64;
  i.nq = static_cast<std::uint8_t>(proto::kNq);
  i.nx = static_cast<std::uint8_t>(proto::kNx);
  i.nu = static_cast<std::uint8_t>(proto::kNu);
  i.ny = static_cast<std::uint8_t>(proto::kNy);
  i.nr = static_cast<std::uint8_t>(proto::kNr);
  i.nyc = static_cast<std::uint8_t>(proto::kNyc);
  i.horizon_capacity = static_cast<std::uint16_t>(kMaxHorizon);
  i.reference_capacity = static_cast<std::uint16_t>(kMaxStreamPoints);
  i.target = static_cast<std::uint8_t>(g_target);
  i.workspace_m = kWorkspaceM;
  i.plausible_margin_m = kPlausibleMarginM;
  // The parameter names after dt, comma-separated, in CONFIGURE params order.
  static const char* const names[] = VIRHC_PARAM_NAMES;
  char* out = i.param_names;
  const char* const end = i.param_names + proto::Info::kParamNamesLen;
  for (std::size_t k = 1; k < sizeof names / sizeof names[0]; ++k) {
    if (k > 1 && out < end) *out++ = ',';
    for (const char* c = names[k]; *c != '\0' && out < end; ++c) *out++ = *c;
  }
  // The model's own limits: what CONFIGURE limits default to and may not exceed (as the
  // description gives them, whatever the core's Real).
  ModelFacts::input_limits(i.input_min, i.input_max, i.input_speed_max);
  proto::copy_text(i.discretization, proto::Info::kDiscretizationLen, VIRHC_DISCRETIZATION);
  i.max_substeps = static_cast<std::uint8_t>(kMaxSubsteps);
  return i;
}

proto::Command to_message(const CommandOut& c) {
  proto::Command m{};
  m.tick = c.tick;
  m.mode = static_cast<std::uint8_t>(c.mode);
  m.flags = c.flags;
  for (int i = 0; i < kNu; ++i) {
    m.velocity[i] = c.velocity[i];
    m.target[i] = c.target[i];
  }
  return m;
}

static_assert(proto::Faults::kFieldCount == 24, "a FAULTS field was added: fill it in faults()");
proto::Faults faults() {
  const proto::LinkCounters& l = g_decoder.counters();
  const CoreCounters& c = g_core.counters();
  proto::Faults f{};
  f.frames_ok = l.frames_ok;
  f.cobs_errors = l.cobs_errors;
  f.crc_errors = l.crc_errors;
  f.short_frames = l.short_frames;
  f.oversize_frames = l.oversize_frames;
  f.version_errors = g_faults.version_errors;
  f.unknown_type = g_faults.unknown_type;
  f.bad_length = g_faults.bad_length;
  f.bad_value = g_faults.bad_value;
  f.bad_mode = g_faults.bad_mode;
  f.rejected_measurements = c.rejected_measurements;
  f.missing_measurements = c.missing_measurements;
  f.watchdog_trips = c.watchdog_trips;
  f.vi_failures = c.vi_failures;
  f.solver_failures = c.solver_failures;
  f.deadline_misses = g_faults.deadline_misses;
  f.reference_overflow = c.reference_overflow;
  f.stack_high_water_bytes = hal::stack_high_water_bytes();
  f.stack_size_bytes = hal::stack_size_bytes();
  f.estimator_resets = c.estimator_resets;
  f.nonfinite_faults = c.nonfinite_faults;
  f.clamped_commands = c.clamped_commands;
  f.stop_reason = static_cast<std::uint32_t>(g_core.stop_reason());
  f.input_gap_max_us = g_faults.input_gap_max_us;
  return f;
}

void refuse_mode(const proto::Packet& p, const char* text) {
  ++g_faults.bad_mode;
  send_error(p, ErrorCode::BadMode, proto::kNoField, text);
}

// STOP / ESTOP / RESET: refused in mode @p refused_in (if @p why), else done and acked.
template <class Action>
void mode_change(const proto::Packet& p, Mode refused_in, const char* why, Action action) {
  if (why && g_core.mode() == refused_in) {
    refuse_mode(p, why);
    return;
  }
  action();
  send_ack(p);
}

void on_configure(const proto::Packet& p, const proto::Configure& m) {
  if (g_core.mode() == Mode::Run || g_core.mode() == Mode::Estop || g_estops_ahead > 0) {
    refuse_mode(p, "CONFIGURE not allowed in RUN or ESTOP");
    return;
  }
  proto::Refusal why;
  if (!proto::validate(m, &why)) {
    refuse_value(p, why);
    return;
  }
  ConfigError err;
  if (!g_core.configure(from_message(m), &err)) {
    ++g_faults.bad_value;
    send_error(p, err.over_capacity ? ErrorCode::OverCapacity : ErrorCode::BadValue, err.field, err.message);
    return;
  }
  send_ack(p);
}

void on_start(const proto::Packet& p) {
  const Mode mode = g_core.mode();
  if (mode == Mode::Run || mode == Mode::Estop || g_estops_ahead > 0) {
    refuse_mode(p, "START not allowed in RUN or ESTOP");
    return;
  }
  if (!g_core.configured()) {
    send_error(p, ErrorCode::NotConfigured, proto::kNoField, "START before CONFIGURE");
    return;
  }
  const StartReport r = g_core.start();
  if (!r.ok) {
    if (r.preempted || g_core.mode() == Mode::Estop) {
      send_error(p, ErrorCode::SolverFailed, proto::kNoField, "START preempted by ESTOP");
    } else if (r.field != kFieldNone) {
      // A configuration that cannot work: name the field to change.
      ++g_faults.bad_value;
      send_error(p, ErrorCode::BadValue, r.field, r.message);
    } else {
      send_error(p, ErrorCode::SolverFailed, proto::kNoField, r.message);
    }
    return;
  }
  proto::Started s{};
  s.controller = static_cast<std::uint8_t>(g_core.config().controller);
  const bool plan = r.status != SolveStatus::None;
  s.status = plan && r.status != SolveStatus::Converged ? static_cast<std::uint8_t>(r.status) : 0;
  s.iterations = static_cast<std::uint16_t>(r.iterations);
  s.cost = r.cost;
  s.dcost = r.dcost;
  s.compute_us = r.compute_us;
  s.substeps = static_cast<std::uint8_t>(g_core.config().substeps);
  send(s, p.seq);
}

void on_measurement(const proto::Packet& p, const proto::Measurement& m, std::uint64_t received_us) {
  // Reserved flag bits: refused (ERROR, counted) and then handled as a sample flagged
  // missing, so the tick still gets its COMMAND and counts toward the no-measurement stop
  // (a plant left on its last velocity until the watchdog would keep moving).
  proto::Refusal why;
  const bool accepted = proto::validate(m, &why);
  if (!accepted) refuse_value(p, why);
  const bool valid = accepted && (m.flags & proto::kMeasValid) != 0;
  const CommandOut cmd = g_core.on_measurement(m.tick, m.time, valid, from_wire<Config>(m.q), received_us);
  send(to_message(cmd), p.seq);
  if (g_core.mode() != Mode::Run) return;
  // How long sending took depends on the line; what the optimizer takes must not.
  hal::mark_time();
  const TelemetryOut t = g_core.finish_tick();
  proto::Telemetry tel{};
  tel.tick = t.tick;
  for (int i = 0; i < kNx; ++i) tel.estimate[i] = t.estimate[i];
  tel.iterations = static_cast<std::uint16_t>(t.solve.iterations);
  tel.cost = t.solve.cost;
  tel.dcost = t.solve.dcost;
  tel.solver_status = static_cast<std::uint8_t>(t.solve.status);
  tel.measurement_status = static_cast<std::uint8_t>(t.measurement);
  tel.nis = t.nis;
  tel.compute_us = t.solve.compute_us;
  tel.budget_us = t.budget_us;
  const std::uint64_t elapsed = hal::now_us() - received_us;
  tel.tick_us = elapsed > 0xffffffffu ? 0xffffffffu : static_cast<std::uint32_t>(elapsed);
  const double period_us = 1e6 / g_core.config().rate_hz;
  tel.deadline_missed = tel.tick_us > period_us ? 1 : 0;
  g_faults.deadline_misses += tel.deadline_missed;
  send(tel, p.seq);
}

void handle(const proto::Packet& p, std::uint64_t received_us) {
  if (p.version != proto::kVersion) {
    ++g_faults.version_errors;
    send_error(p, ErrorCode::BadVersion, proto::kNoField, "packet version differs (INFO has ours)");
    return;
  }
  bool length_ok = true;
  switch (p.type) {
    case MsgType::Hello: {
      proto::Hello m;
      if ((length_ok = proto::decode(p.payload, p.len, &m))) send(info(), p.seq);
      break;
    }
    case MsgType::Configure: {
      static proto::Configure m;
      if ((length_ok = proto::decode(p.payload, p.len, &m))) on_configure(p, m);
      break;
    }
    case MsgType::Start: {
      proto::Start m;
      if ((length_ok = proto::decode(p.payload, p.len, &m))) on_start(p);
      break;
    }
    case MsgType::Stop: {
      proto::Stop m;
      if ((length_ok = proto::decode(p.payload, p.len, &m)))
        mode_change(p, Mode::Estop, "STOP not allowed in ESTOP", [] { g_core.stop(); });
      break;
    }
    case MsgType::Estop: {
      proto::Estop m;
      if ((length_ok = proto::decode(p.payload, p.len, &m))) {
        if (g_estops_ahead > 0) --g_estops_ahead;  // the look-ahead acted on this one already
        mode_change(p, Mode::Estop, nullptr, [] { g_core.estop(); });
      }
      break;
    }
    case MsgType::Reset: {
      proto::Reset m;
      if (!(length_ok = proto::decode(p.payload, p.len, &m))) break;
      if (g_estops_ahead > 0) {
        refuse_mode(p, "RESET not allowed with an ESTOP pending");
      } else {
        mode_change(p, Mode::Run, "RESET not allowed in RUN", [] { g_core.reset(); });
      }
      break;
    }
    case MsgType::GetFaults: {
      proto::GetFaults m;
      if ((length_ok = proto::decode(p.payload, p.len, &m))) send(faults(), p.seq);
      break;
    }
    case MsgType::Measurement: {
      proto::Measurement m;
      if ((length_ok = proto::decode(p.payload, p.len, &m))) on_measurement(p, m, received_us);
      break;
    }
    case MsgType::ReferencePoint: {
      proto::ReferencePoint m;
      if (!(length_ok = proto::decode(p.payload, p.len, &m))) break;
      proto::Refusal why;
      if (!proto::validate(m, &why)) {
        refuse_value(p, why);
      } else if (!g_core.push_reference(m.time, from_wire<Output>(m.y))) {
        refuse_value(p, {static_cast<std::uint8_t>(proto::ReferencePointField::Time), "time: not later than the last point"});
      }
      break;
    }
    default:
      ++g_faults.unknown_type;
      send_error(p, ErrorCode::UnknownType, proto::kNoField, "unknown message type");
      return;
  }
  if (!length_ok) {
    ++g_faults.bad_length;
    send_error(p, ErrorCode::BadLength, proto::kNoField, "payload length wrong for the type");
  }
}

}  // namespace

void init(Target target) {
  // Every global back to its power-up state, so that init() is also a full reset (the
  // fuzz harness runs each input from here).
  g_core.~ControlCore();
  new (&g_core) ControlCore(&hal_clock);
  g_core.set_preempt(&preempt_now);
  new (&g_decoder) proto::FrameDecoder();  // rebuilt in place: a packet points into its decoder
  new (&g_lookahead) decltype(g_lookahead)();
  g_faults = LinkFaults{};
  g_pending_head = g_pending_tail = 0;
  g_last_look_us = 0;
  g_estops_ahead = 0;
  g_target = target;
}

void poll(std::uint32_t wait_us) {
  if (g_pending_head == g_pending_tail) {
    ingest(hal::now_us());
    if (g_pending_head == g_pending_tail) {
      hal::wait_for_input(wait_us);
      ingest(hal::now_us());
    }
  }
  while (g_pending_head != g_pending_tail) {
    // Stamp each packet when its last byte is in: budgets and tick times then count
    // only what the firmware did with it (not how the line chunked the bytes).
    if (!g_decoder.push(g_pending[g_pending_tail++ % kPendingSize])) continue;
    const std::uint64_t now = hal::now_us();
    g_last_look_us = now;
    handle(g_decoder.packet(), now);
    note_look(hal::now_us());
  }
  CommandOut cmd;
  if (g_core.check_watchdog(hal::now_us(), &cmd)) send(to_message(cmd), 0);
}

void send_log(std::uint8_t level, const char* text) {
  proto::Log log{};
  log.level = level;
  proto::copy_text(log.text, proto::Log::kTextLen, text);
  send(log, 0);
}

}  // namespace virhc::firmware
