/**
 * @file test_protocol.cpp
 * @brief The firmware's protocol codec (runtime/protocol/) against runtime/protocol.md and
 * the vectors shared with the Python codec (runtime/protocol/protocol_vectors.txt, read at
 * run time relative to the working directory, which ctest sets to the source root).
 *
 * The expected field values of the good vectors are written out here a second time (the
 * JSON comments in the file carry the same numbers): that is the cross-check between the
 * Python encoder that wrote the file and this decoder/encoder.
 */
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>

#include "check.hpp"
#include "protocol/cobs.hpp"
#include "protocol/crc16.hpp"
#include "protocol/frame.hpp"
#include "protocol/messages.hpp"

using namespace virhc::proto;

namespace {

// --- the vector file --------------------------------------------------------------------
struct Vector {
  char name[64];
  char expect[32];  // "expect" of the JSON comment, "" for good vectors
  std::uint8_t frame[1400];
  std::size_t len;
};

constexpr std::size_t kMaxVectors = 64;
Vector g_vectors[kMaxVectors];
std::size_t g_count = 0;
bool g_loaded = false;

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

void copy_json_string(const char* line, const char* key, char* out, std::size_t cap) {
  out[0] = '\0';
  const char* at = std::strstr(line, key);
  if (!at) return;
  at += std::strlen(key);
  std::size_t n = 0;
  while (*at && *at != '"' && n + 1 < cap) out[n++] = *at++;
  out[n] = '\0';
}

bool load_vectors() {
  if (g_loaded) return g_count > 0;
  g_loaded = true;
  std::FILE* f = std::fopen("runtime/protocol/protocol_vectors.txt", "r");
  if (!f) {
    std::printf("  cannot open runtime/protocol/protocol_vectors.txt (run from the source root)\n");
    return false;
  }
  static char line[8192];
  char expect[32] = "";
  char described[64] = "";
  while (std::fgets(line, sizeof line, f)) {
    std::size_t n = std::strlen(line);
    while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r')) line[--n] = '\0';
    if (n == 0) continue;
    if (line[0] == '#') {
      if (std::strncmp(line, "# {", 3) == 0) {
        copy_json_string(line, "\"name\": \"", described, sizeof described);
        copy_json_string(line, "\"expect\": \"", expect, sizeof expect);
      }
      continue;
    }
    if (g_count == kMaxVectors) break;
    Vector& v = g_vectors[g_count];
    const char* space = std::strchr(line, ' ');
    if (!space || static_cast<std::size_t>(space - line) >= sizeof v.name) continue;
    std::memcpy(v.name, line, static_cast<std::size_t>(space - line));
    v.name[space - line] = '\0';
    // The comment before a vector must describe that vector.
    CHECK(std::strcmp(described, v.name) == 0);
    std::strcpy(v.expect, expect);
    expect[0] = described[0] = '\0';
    const char* hex = space + 1;
    const std::size_t digits = std::strlen(hex);
    CHECK(digits % 2 == 0 && digits / 2 <= sizeof v.frame);
    v.len = 0;
    for (std::size_t i = 0; i + 1 < digits && v.len < sizeof v.frame; i += 2) {
      const int hi = hex_digit(hex[i]);
      const int lo = hex_digit(hex[i + 1]);
      CHECK(hi >= 0 && lo >= 0);
      v.frame[v.len++] = static_cast<std::uint8_t>(hi * 16 + lo);
    }
    ++g_count;
  }
  std::fclose(f);
  return g_count > 0;
}

const Vector* find_vector(const char* name) {
  for (std::size_t i = 0; i < g_count; ++i) {
    if (std::strcmp(g_vectors[i].name, name) == 0) return &g_vectors[i];
  }
  std::printf("  vector %s missing\n", name);
  return nullptr;
}

bool starts_with(const char* s, const char* prefix) {
  return std::strncmp(s, prefix, std::strlen(prefix)) == 0;
}

// --- helpers ----------------------------------------------------------------------------
std::uint32_t error_total(const LinkCounters& c) {
  return c.cobs_errors + c.crc_errors + c.short_frames + c.oversize_frames;
}

long counter_by_name(const LinkCounters& c, const char* name) {
  if (std::strcmp(name, "frames_ok") == 0) return c.frames_ok;
  if (std::strcmp(name, "cobs_errors") == 0) return c.cobs_errors;
  if (std::strcmp(name, "crc_errors") == 0) return c.crc_errors;
  if (std::strcmp(name, "short_frames") == 0) return c.short_frames;
  if (std::strcmp(name, "oversize_frames") == 0) return c.oversize_frames;
  return -1;
}

/** Feed @p n bytes; returns how many packets came out, copying the last into @p last. */
struct Fed {
  int packets = 0;
  Packet last{};
  std::uint8_t payload[kMaxPayload] = {};
};

void feed(FrameDecoder& dec, const std::uint8_t* data, std::size_t n, Fed* fed) {
  for (std::size_t i = 0; i < n; ++i) {
    if (dec.push(data[i])) {
      ++fed->packets;
      fed->last = dec.packet();
      std::memcpy(fed->payload, dec.packet().payload, dec.packet().len);
      fed->last.payload = fed->payload;
    }
  }
}

/** Deterministic pseudo-random numbers (xorshift64*), so failures reproduce. */
struct Rng {
  std::uint64_t s;
  explicit Rng(std::uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ull + 1) {}
  std::uint64_t next() {
    s ^= s >> 12;
    s ^= s << 25;
    s ^= s >> 27;
    return s * 0x2545F4914F6CDD1Dull;
  }
  std::uint32_t below(std::uint32_t n) { return static_cast<std::uint32_t>(next() % n); }
  std::uint8_t byte() { return static_cast<std::uint8_t>(next() >> 56); }
  double real() {
    // Mostly ordinary values, sometimes the awkward ones, always a valid bit pattern.
    switch (below(10)) {
      case 0: return std::numeric_limits<double>::quiet_NaN();
      case 1: return -std::numeric_limits<double>::infinity();
      case 2: return -0.0;
      case 3: {
        const std::uint64_t bits = next();
        double d;
        std::memcpy(&d, &bits, sizeof d);
        return d;
      }
      default: return (static_cast<double>(next() >> 11) / 9007199254740992.0 - 0.5) * 2e3;
    }
  }
};

// --- field-wise equality (doubles bit for bit, texts up to their NUL) --------------------
template <std::size_t N>
bool same(const double (&a)[N], const double (&b)[N]) {
  return std::memcmp(a, b, sizeof a) == 0;
}
bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool equal(const Hello&, const Hello&) { return true; }
bool equal(const Start&, const Start&) { return true; }
bool equal(const Stop&, const Stop&) { return true; }
bool equal(const Estop&, const Estop&) { return true; }
bool equal(const GetFaults&, const GetFaults&) { return true; }
bool equal(const Reset&, const Reset&) { return true; }

bool equal(const Info& a, const Info& b) {
  return a.protocol_version == b.protocol_version && a.generator_version == b.generator_version &&
         std::strcmp(a.model_name, b.model_name) == 0 && a.model_hash == b.model_hash &&
         a.nq == b.nq && a.nx == b.nx && a.nu == b.nu && a.horizon_capacity == b.horizon_capacity &&
         a.target == b.target;
}

bool equal(const Configure& a, const Configure& b) {
  return a.controller == b.controller && a.flags == b.flags && a.horizon == b.horizon &&
         a.max_iterations == b.max_iterations && same(a.rate_hz, b.rate_hz) &&
         a.budget_us == b.budget_us && same(a.tolerance, b.tolerance) &&
         same(a.duration_s, b.duration_s) && same(a.q_diag, b.q_diag) && same(a.r_diag, b.r_diag) &&
         same(a.p_diag, b.p_diag) && same(a.limits, b.limits) && same(a.reference, b.reference) &&
         same(a.meas_std, b.meas_std) && same(a.proc_std, b.proc_std) &&
         same(a.watchdog_s, b.watchdog_s);
}

bool equal(const Started& a, const Started& b) {
  return a.controller == b.controller && a.status == b.status && a.iterations == b.iterations &&
         same(a.cost, b.cost) && same(a.dcost, b.dcost) && a.compute_us == b.compute_us;
}

bool equal(const Ack& a, const Ack& b) {
  return a.acked_type == b.acked_type && a.acked_seq == b.acked_seq;
}

bool equal(const Measurement& a, const Measurement& b) {
  return a.tick == b.tick && same(a.time, b.time) && a.flags == b.flags && same(a.q, b.q);
}

bool equal(const ReferencePoint& a, const ReferencePoint& b) {
  return same(a.time, b.time) && same(a.xm, b.xm) && same(a.ym, b.ym);
}

bool equal(const Command& a, const Command& b) {
  return a.tick == b.tick && a.mode == b.mode && a.flags == b.flags &&
         same(a.velocity, b.velocity) && same(a.target, b.target);
}

bool equal(const Telemetry& a, const Telemetry& b) {
  return a.tick == b.tick && same(a.estimate, b.estimate) && a.iterations == b.iterations &&
         same(a.cost, b.cost) && same(a.dcost, b.dcost) && a.solver_status == b.solver_status &&
         a.measurement_status == b.measurement_status && a.compute_us == b.compute_us &&
         a.tick_us == b.tick_us && a.budget_us == b.budget_us &&
         a.deadline_missed == b.deadline_missed;
}

bool equal(const Faults& a, const Faults& b) {
  return a.frames_ok == b.frames_ok && a.cobs_errors == b.cobs_errors &&
         a.crc_errors == b.crc_errors && a.short_frames == b.short_frames &&
         a.oversize_frames == b.oversize_frames && a.version_errors == b.version_errors &&
         a.unknown_type == b.unknown_type && a.bad_length == b.bad_length &&
         a.bad_value == b.bad_value && a.bad_mode == b.bad_mode &&
         a.rejected_measurements == b.rejected_measurements &&
         a.missing_measurements == b.missing_measurements &&
         a.watchdog_trips == b.watchdog_trips && a.vi_failures == b.vi_failures &&
         a.solver_failures == b.solver_failures && a.deadline_misses == b.deadline_misses &&
         a.reference_overflow == b.reference_overflow &&
         a.stack_high_water_bytes == b.stack_high_water_bytes &&
         a.stack_size_bytes == b.stack_size_bytes;
}

bool equal(const Log& a, const Log& b) {
  return a.level == b.level && std::strcmp(a.text, b.text) == 0;
}

bool equal(const Error& a, const Error& b) {
  return a.request_type == b.request_type && a.request_seq == b.request_seq && a.code == b.code &&
         a.field == b.field && std::strcmp(a.message, b.message) == 0;
}

template <std::size_t N>
void fill(double (&dst)[N], const double (&src)[N]) {
  std::memcpy(dst, src, sizeof dst);
}

/** What the message layer of the firmware would count for a CRC-good packet, or nullptr. */
template <class T>
const char* length_check(const Packet& p) {
  T scratch{};
  return decode(p.payload, p.len, &scratch) ? nullptr : "bad_length";
}

const char* message_level_error(const Packet& p) {
  if (p.version != kVersion) return "version_errors";
  switch (p.type) {
    case MsgType::Hello: return length_check<Hello>(p);
    case MsgType::Configure: return length_check<Configure>(p);
    case MsgType::Start: return length_check<Start>(p);
    case MsgType::Stop: return length_check<Stop>(p);
    case MsgType::Estop: return length_check<Estop>(p);
    case MsgType::GetFaults: return length_check<GetFaults>(p);
    case MsgType::Reset: return length_check<Reset>(p);
    case MsgType::Measurement: return length_check<Measurement>(p);
    case MsgType::ReferencePoint: return length_check<ReferencePoint>(p);
    case MsgType::Ack: return length_check<Ack>(p);
    case MsgType::Info: return length_check<Info>(p);
    case MsgType::Started: return length_check<Started>(p);
    case MsgType::Command: return length_check<Command>(p);
    case MsgType::Telemetry: return length_check<Telemetry>(p);
    case MsgType::Faults: return length_check<Faults>(p);
    case MsgType::Log: return length_check<Log>(p);
    case MsgType::Error: return length_check<Error>(p);
  }
  return "unknown_type";
}

/** Decode vector @p name to exactly @p expected and re-encode it to the same bytes. */
template <class T>
void check_good(const char* name, std::uint8_t seq, const T& expected) {
  const int before = ::virhc_test::failures();
  const Vector* v = find_vector(name);
  CHECK(v != nullptr);
  if (!v) return;
  CHECK(v->expect[0] == '\0');
  FrameDecoder dec;
  Fed fed;
  feed(dec, v->frame, v->len, &fed);
  CHECK(fed.packets == 1);
  CHECK(dec.counters().frames_ok == 1 && error_total(dec.counters()) == 0);
  CHECK(fed.last.version == kVersion);
  CHECK(fed.last.type == T::kType);
  CHECK(fed.last.seq == seq);
  CHECK(message_level_error(fed.last) == nullptr);
  T got{};
  CHECK(decode(fed.last.payload, fed.last.len, &got));
  CHECK(equal(got, expected));
  std::uint8_t out[kMaxFrame];
  std::size_t n = encode_message(got, seq, out, sizeof out);
  CHECK(n == v->len && std::memcmp(out, v->frame, v->len) == 0);
  n = encode_message(expected, seq, out, sizeof out);
  CHECK(n == v->len && std::memcmp(out, v->frame, v->len) == 0);
  if (::virhc_test::failures() != before) std::printf("  in vector %s\n", name);
}

Configure split_configure() {
  Configure c{};
  c.controller = 3;
  c.flags = 3;
  c.horizon = 257;
  c.max_iterations = 258;
  c.rate_hz = 12.3;
  c.budget_us = 0x01010101u;
  c.tolerance = 0.11;
  c.duration_s = 9.9;
  fill(c.q_diag, {0.1, 0.2, 0.3, 0.4, 0.6, 0.7, 0.9, 1.1});
  fill(c.r_diag, {1.3, 1.7});
  fill(c.p_diag, {2.2, 2.3, 3.3, 4.4, 6.6, 7.7, 8.8, 9.9});
  fill(c.limits, {0.13, 0.17, 0.19, 0.23, 0.29, 0.31});
  fill(c.reference, {0.37, 0.41, 0.43, 0.47, 0.53});
  fill(c.meas_std, {0.59, 0.61, 0.67, 0.71});
  fill(c.proc_std, {0.73, 0.79, 0.83, 0.89, 0.97, 0.05, 0.15, 0.35});
  c.watchdog_s = 0.45;
  return c;
}

}  // namespace

// --- CRC and COBS ---------------------------------------------------------------------
TEST(crc_check_value) {
  const std::uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  CHECK(crc16(check, sizeof check) == 0x29B1);
  CHECK(crc16(check, 0) == 0xFFFF);
  CHECK(crc16(check + 4, 5, crc16(check, 4)) == 0x29B1);
  std::uint16_t crc = kCrcInit;
  for (std::uint8_t b : check) crc = crc16_update(crc, b);
  CHECK(crc == 0x29B1);
}

TEST(cobs_known_encodings) {
  struct Case {
    std::uint8_t in[8];
    std::size_t in_len;
    std::uint8_t out[8];
    std::size_t out_len;
  };
  const Case cases[] = {
      {{}, 0, {0x01}, 1},
      {{0x00}, 1, {0x01, 0x01}, 2},
      {{0x00, 0x00}, 2, {0x01, 0x01, 0x01}, 3},
      {{0x11, 0x22, 0x00, 0x33}, 4, {0x03, 0x11, 0x22, 0x02, 0x33}, 5},
      {{0x11, 0x22, 0x33, 0x44}, 4, {0x05, 0x11, 0x22, 0x33, 0x44}, 5},
      {{0x11, 0x00, 0x00, 0x00}, 4, {0x02, 0x11, 0x01, 0x01, 0x01}, 5},
  };
  for (const Case& c : cases) {
    std::uint8_t enc[16];
    std::uint8_t dec[16];
    const std::size_t n = cobs_encode(c.in, c.in_len, enc, sizeof enc);
    CHECK(n == c.out_len && std::memcmp(enc, c.out, n) == 0);
    std::size_t m = 99;
    CHECK(cobs_decode(c.out, c.out_len, dec, sizeof dec, &m));
    CHECK(m == c.in_len && std::memcmp(dec, c.in, m) == 0);
  }
  // 254 non-zero bytes: one full block, no trailing empty block.
  std::uint8_t in[255];
  std::uint8_t enc[260];
  for (int i = 0; i < 255; ++i) in[i] = static_cast<std::uint8_t>(i + 1);
  CHECK(cobs_encode(in, 254, enc, sizeof enc) == 255 && enc[0] == 0xFF);
  // 255 non-zero bytes (01..FF): FF <01..FE> 02 FF.
  CHECK(cobs_encode(in, 255, enc, sizeof enc) == 257 && enc[0] == 0xFF && enc[255] == 0x02 &&
        enc[256] == 0xFF);
}

TEST(cobs_round_trips) {
  const std::size_t lengths[] = {0, 1, 2, 253, 254, 255, 256, 507, 508, 509, 512, 1000};
  Rng rng(1);
  for (std::size_t n : lengths) {
    for (int pattern = 0; pattern < 4; ++pattern) {
      static std::uint8_t in[1000], enc[1010], dec[1010];
      for (std::size_t i = 0; i < n; ++i) {
        switch (pattern) {
          case 0: in[i] = rng.byte(); break;                                       // random
          case 1: in[i] = rng.below(4) == 0 ? rng.byte() : 0; break;               // zero-heavy
          case 2: in[i] = 0; break;                                                // all zeros
          default: in[i] = static_cast<std::uint8_t>(1 + rng.below(255)); break;   // no zeros
        }
      }
      const std::size_t e = cobs_encode(in, n, enc, sizeof enc);
      CHECK(e >= 1 && e <= cobs_max_encoded(n));
      CHECK(std::memchr(enc, 0, e) == nullptr);
      std::size_t d = 0;
      CHECK(cobs_decode(enc, e, dec, sizeof dec, &d));
      CHECK(d == n && std::memcmp(dec, in, n) == 0);
      // In place, as the decoder may be used on its own input buffer.
      CHECK(cobs_decode(enc, e, enc, sizeof enc, &d));
      CHECK(d == n && std::memcmp(enc, in, n) == 0);
      // Every capacity short of the need fails cleanly.
      const std::size_t e2 = cobs_encode(in, n, dec, sizeof dec);
      CHECK(e2 == e);
      CHECK(cobs_encode(in, n, dec, e - 1) == 0);
    }
  }
  CHECK(cobs_max_encoded(kMaxPacket) == kMaxEncoded);
}

TEST(cobs_decode_rejects_malformed) {
  std::uint8_t out[600];
  std::size_t n = 0;
  const std::uint8_t with_zero[] = {0x05, 0x01, 0x00, 0x03, 0x04};
  const std::uint8_t overrun[] = {0x05, 0x01, 0x02, 0x03};
  CHECK(!cobs_decode(with_zero, 0, out, sizeof out, &n));  // empty
  CHECK(!cobs_decode(with_zero, sizeof with_zero, out, sizeof out, &n));
  CHECK(!cobs_decode(overrun, sizeof overrun, out, sizeof out, &n));
  // FF <254 bytes> 01 is not canonical (it decodes like FF <254 bytes>).
  std::uint8_t noncanonical[256];
  noncanonical[0] = 0xFF;
  for (int i = 1; i <= 254; ++i) noncanonical[i] = static_cast<std::uint8_t>(i);
  noncanonical[255] = 0x01;
  CHECK(cobs_decode(noncanonical, 255, out, sizeof out, &n) && n == 254);
  CHECK(!cobs_decode(noncanonical, 256, out, sizeof out, &n));
  // ... but FF <254 bytes> 01 01 is canonical: 254 bytes and a zero.
  std::uint8_t two[257];
  std::memcpy(two, noncanonical, 256);
  two[256] = 0x01;
  CHECK(cobs_decode(two, 257, out, sizeof out, &n) && n == 255 && out[254] == 0);
  // Output capacity is respected.
  const std::uint8_t ok[] = {0x03, 0x11, 0x22, 0x02, 0x33};
  CHECK(!cobs_decode(ok, sizeof ok, out, 3, &n));
  CHECK(cobs_decode(ok, sizeof ok, out, 4, &n) && n == 4);
}

// --- the shared vectors -----------------------------------------------------------------
TEST(vectors_file_loads) {
  CHECK(load_vectors());
  CHECK(g_count >= 30);
  int good = 0, bad = 0, reject = 0;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    CHECK(v.len >= 2 && v.frame[v.len - 1] == 0);
    if (starts_with(v.name, "bad_")) {
      ++bad;
      CHECK(counter_by_name(LinkCounters{}, v.expect) >= 0);
    } else if (starts_with(v.name, "reject_")) {
      ++reject;
      CHECK(v.expect[0] != '\0');
    } else {
      ++good;
    }
  }
  CHECK(good >= 17 && bad >= 4 && reject >= 3);
}

TEST(good_vectors_decode_to_the_documented_values) {
  if (!load_vectors()) return;
  check_good("hello", 1, Hello{});

  Info info{};
  info.protocol_version = 1;
  info.generator_version = 1;
  std::strcpy(info.model_name, "crane");
  info.model_hash = 0xB94BB8712EC8D863ull;
  info.nq = 4;
  info.nx = 8;
  info.nu = 2;
  info.horizon_capacity = 64;
  info.target = 1;
  check_good("info", 1, info);

  Configure cfg{};
  cfg.controller = 2;
  cfg.flags = 1;
  cfg.horizon = 20;
  cfg.max_iterations = 10;
  cfg.rate_hz = 10.0;
  cfg.budget_us = 80000;
  cfg.tolerance = 1e-6;
  cfg.duration_s = 30.0;
  fill(cfg.q_diag, {100.0, 100.0, 1.0, 1.0, 0.1, 0.1, 0.01, 0.01});
  fill(cfg.r_diag, {0.5, 0.5});
  fill(cfg.p_diag, {1000.0, 1000.0, 10.0, 10.0, 1.0, 1.0, 0.1, 0.1});
  fill(cfg.limits, {-0.6, 0.6, 0.3, 1.2, 0.4, 0.25});
  fill(cfg.reference, {0.2, 0.15, 4.0, 12.0, 0.7});
  fill(cfg.meas_std, {0.002, 0.002, 0.0005, 0.0005});
  fill(cfg.proc_std, {1e-4, 1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-2, 1e-2});
  cfg.watchdog_s = 0.5;
  check_good("configure", 2, cfg);
  check_good("configure_cobs_split", 0x55, split_configure());

  check_good("start", 3, Start{});
  Started started{};
  started.controller = 4;
  started.status = 0;
  started.iterations = 37;
  started.cost = 12.5;
  started.dcost = -3.25e-7;
  started.compute_us = 1234567;
  check_good("started", 3, started);
  check_good("stop", 4, Stop{});
  check_good("ack", 4, Ack{MsgType::Stop, 4});
  check_good("estop", 5, Estop{});
  check_good("get_faults", 6, GetFaults{});

  Faults faults{};
  faults.frames_ok = 4321;
  faults.cobs_errors = 1;
  faults.crc_errors = 2;
  faults.short_frames = 3;
  faults.oversize_frames = 4;
  faults.version_errors = 5;
  faults.unknown_type = 6;
  faults.bad_length = 7;
  faults.bad_value = 8;
  faults.bad_mode = 9;
  faults.rejected_measurements = 10;
  faults.missing_measurements = 11;
  faults.watchdog_trips = 12;
  faults.vi_failures = 13;
  faults.solver_failures = 14;
  faults.deadline_misses = 15;
  faults.reference_overflow = 16;
  faults.stack_high_water_bytes = 2048;
  faults.stack_size_bytes = 0xFFFFFFFFu;
  check_good("faults", 6, faults);
  check_good("reset", 7, Reset{});

  Measurement meas{};
  meas.tick = 123456;
  meas.time = 12.3456;
  meas.flags = kMeasValid;
  fill(meas.q, {0.1234, -0.5678, 0.25, 0.75});
  check_good("measurement", 9, meas);
  Measurement missing{};
  missing.tick = 123457;
  missing.time = 12.4456;
  check_good("measurement_missing", 10, missing);

  check_good("reference_point", 11, ReferencePoint{1.5, 0.125, -0.0625});

  Command cmd{};
  cmd.tick = 123456;
  cmd.mode = static_cast<std::uint8_t>(Mode::Run);
  cmd.flags = kCmdClamped | kCmdSafe;
  fill(cmd.velocity, {0.1, -0.2});
  fill(cmd.target, {0.31, 0.72});
  check_good("command", 9, cmd);

  Telemetry tel{};
  tel.tick = 123456;
  fill(tel.estimate, {0.1234, -0.5678, 0.25, 0.75, 0.0125, -0.003, 0.1, -0.2});
  tel.iterations = 3;
  tel.cost = 0.0421;
  tel.dcost = -1.5e-5;
  tel.solver_status = static_cast<std::uint8_t>(SolverStatus::Budget);
  tel.measurement_status = static_cast<std::uint8_t>(MeasurementStatus::Fused);
  tel.compute_us = 7500;
  tel.tick_us = 8125;
  tel.budget_us = 8000;
  tel.deadline_missed = 1;
  check_good("telemetry", 9, tel);

  check_good("log", 0, make_log(LogLevel::Warning, "solver hit the budget at tick 42"));
  char text[Log::kMaxText + 1] = {};
  for (std::size_t i = 0; i < Log::kMaxText; ++i) {
    text[i] = (i % 10) ? static_cast<char>('A' + i % 26) : ' ';
  }
  check_good("log_max", 0, make_log(LogLevel::Fault, text));
  check_good("log_empty", 0, make_log(LogLevel::Info, ""));

  check_good("error", 2,
             make_error(MsgType::Configure, 2, ErrorCode::OverCapacity,
                        static_cast<std::uint8_t>(ConfigureField::Horizon),
                        "horizon over capacity"));
  check_good("error_no_field", 3,
             make_error(MsgType::Start, 3, ErrorCode::NotConfigured, kNoField,
                        "START before CONFIGURE"));
}

TEST(every_good_vector_is_checked) {
  if (!load_vectors()) return;
  // Guards against a vector added to the file without expected values here.
  const char* known[] = {"hello", "info", "configure", "configure_cobs_split", "start",
                         "started", "stop", "ack", "estop", "get_faults", "faults", "reset",
                         "measurement", "measurement_missing", "reference_point", "command",
                         "telemetry", "log", "log_max", "log_empty", "error", "error_no_field"};
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (starts_with(v.name, "bad_") || starts_with(v.name, "reject_")) continue;
    bool found = false;
    for (const char* k : known) found = found || std::strcmp(k, v.name) == 0;
    if (!found) std::printf("  vector %s has no expected values in this test\n", v.name);
    CHECK(found);
  }
}

TEST(configure_cobs_split_needs_a_full_block) {
  if (!load_vectors()) return;
  const Vector* v = find_vector("configure_cobs_split");
  CHECK(v && v->frame[0] == 0xFF);
}

TEST(reject_vectors_reach_the_message_layer) {
  if (!load_vectors()) return;
  int seen = 0;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (!starts_with(v.name, "reject_")) continue;
    ++seen;
    FrameDecoder dec;
    Fed fed;
    feed(dec, v.frame, v.len, &fed);
    CHECK(fed.packets == 1);
    CHECK(dec.counters().frames_ok == 1 && error_total(dec.counters()) == 0);
    const char* err = fed.packets == 1 ? message_level_error(fed.last) : nullptr;
    CHECK(err != nullptr && std::strcmp(err, v.expect) == 0);
    if (!err || std::strcmp(err, v.expect) != 0) std::printf("  in vector %s\n", v.name);
  }
  CHECK(seen >= 3);
}

TEST(bad_vectors_increment_exactly_their_counter) {
  if (!load_vectors()) return;
  int seen = 0;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (!starts_with(v.name, "bad_")) continue;
    ++seen;
    FrameDecoder dec;
    Fed fed;
    feed(dec, v.frame, v.len, &fed);
    const LinkCounters& c = dec.counters();
    const bool ok = fed.packets == 0 && counter_by_name(c, v.expect) == 1 && error_total(c) == 1 &&
                    c.frames_ok == 0;
    if (!ok) std::printf("  in vector %s\n", v.name);
    CHECK(ok);
    // Back in sync: the next good frame comes through.
    const Vector* hello = find_vector("hello");
    if (hello) feed(dec, hello->frame, hello->len, &fed);
    CHECK(fed.packets == 1 && dec.counters().frames_ok == 1);
  }
  CHECK(seen >= 4);
}

// --- streaming behaviour ----------------------------------------------------------------
TEST(resync_after_garbage) {
  if (!load_vectors()) return;
  Rng rng(7);
  FrameDecoder dec;
  Fed fed;
  const std::uint8_t zeros[2] = {0, 0};
  feed(dec, zeros, 2, &fed);  // lone delimiters are ignored
  CHECK(error_total(dec.counters()) == 0);
  std::uint32_t runs = 0;
  int good = 0;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (starts_with(v.name, "bad_") || starts_with(v.name, "reject_")) continue;
    std::uint8_t garbage[40];
    const std::size_t n = 1 + rng.below(39);
    for (std::size_t k = 0; k < n; ++k) garbage[k] = static_cast<std::uint8_t>(1 + rng.below(255));
    garbage[n - 1] = 0;  // garbage ends at its own delimiter
    feed(dec, garbage, n, &fed);
    ++runs;
    const int before = fed.packets;
    feed(dec, v.frame, v.len, &fed);
    CHECK(fed.packets == before + 1);
    CHECK(fed.last.len <= kMaxPayload);
    ++good;
  }
  CHECK(dec.counters().frames_ok == static_cast<std::uint32_t>(good));
  CHECK(error_total(dec.counters()) == runs);  // each garbage run counted exactly once
}

TEST(garbage_glued_to_a_frame_costs_only_that_frame) {
  if (!load_vectors()) return;
  const Vector* a = find_vector("info");
  const Vector* b = find_vector("measurement");
  if (!a || !b) return;
  FrameDecoder dec;
  Fed fed;
  const std::uint8_t junk[2] = {0x13, 0x37};
  feed(dec, junk, 2, &fed);
  feed(dec, a->frame, a->len, &fed);
  feed(dec, b->frame, b->len, &fed);
  CHECK(fed.packets == 1 && fed.last.type == MsgType::Measurement);
  CHECK(error_total(dec.counters()) == 1);
}

TEST(every_single_bit_flip_is_rejected) {
  if (!load_vectors()) return;
  long flips = 0;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (starts_with(v.name, "bad_")) continue;
    for (std::size_t byte = 0; byte < v.len; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        static std::uint8_t bad[1400];
        std::memcpy(bad, v.frame, v.len);
        bad[byte] = static_cast<std::uint8_t>(bad[byte] ^ (1u << bit));
        FrameDecoder dec;
        Fed fed;
        feed(dec, bad, v.len, &fed);
        const std::uint8_t zero = 0;
        feed(dec, &zero, 1, &fed);  // ends the frame even if its delimiter was hit
        const bool rejected = fed.packets == 0 && error_total(dec.counters()) >= 1;
        // The original frame right after it must still come through, unchanged.
        feed(dec, v.frame, v.len, &fed);
        const bool recovered = fed.packets == 1 && dec.counters().frames_ok == 1;
        if (!rejected || !recovered) {
          std::printf("  vector %s byte %zu bit %d\n", v.name, byte, bit);
        }
        CHECK(rejected && recovered);
        ++flips;
      }
    }
  }
  CHECK(flips > 1000);
}

TEST(truncated_frames_are_rejected) {
  if (!load_vectors()) return;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (starts_with(v.name, "bad_")) continue;
    for (std::size_t cut = 1; cut + 1 < v.len; ++cut) {
      FrameDecoder dec;
      Fed fed;
      feed(dec, v.frame, cut, &fed);
      const std::uint8_t zero = 0;
      feed(dec, &zero, 1, &fed);
      const bool ok = fed.packets == 0 && error_total(dec.counters()) == 1;
      if (!ok) std::printf("  vector %s cut at %zu\n", v.name, cut);
      CHECK(ok);
    }
  }
}

TEST(oversize_stream) {
  if (!load_vectors()) return;
  FrameDecoder dec;
  Fed fed;
  static std::uint8_t junk[5000];
  std::memset(junk, 0x55, sizeof junk);
  feed(dec, junk, sizeof junk, &fed);
  CHECK(dec.counters().oversize_frames == 1);  // counted once, however long
  feed(dec, junk, 100, &fed);
  const std::uint8_t zero = 0;
  feed(dec, &zero, 1, &fed);
  CHECK(dec.counters().oversize_frames == 1 && error_total(dec.counters()) == 1);
  const Vector* v = find_vector("configure");
  if (v) feed(dec, v->frame, v->len, &fed);
  CHECK(fed.packets == 1 && fed.last.type == MsgType::Configure);
}

TEST(longest_frame_is_accepted_and_one_more_byte_is_not) {
  // A 512-byte packet without any zero (CRC included) has the longest frame, 516 bytes.
  std::uint8_t payload[kMaxPayload];
  std::memset(payload, 0x5A, sizeof payload);
  std::uint8_t frame[kMaxFrame + 1];
  std::size_t n = 0;
  for (int last = 1; last < 256 && n != kMaxFrame; ++last) {
    payload[kMaxPayload - 1] = static_cast<std::uint8_t>(last);
    n = encode_frame(static_cast<MsgType>(0x3E), 1, payload, kMaxPayload, frame, sizeof frame);
  }
  CHECK(n == kMaxFrame);
  FrameDecoder dec;
  Fed fed;
  feed(dec, frame, n, &fed);
  CHECK(fed.packets == 1 && fed.last.len == kMaxPayload);
  CHECK(std::memcmp(fed.last.payload, payload, kMaxPayload) == 0);
  CHECK(message_level_error(fed.last) != nullptr &&
        std::strcmp(message_level_error(fed.last), "unknown_type") == 0);
  const std::uint8_t extra = 0x01;
  feed(dec, &extra, 1, &fed);
  feed(dec, frame, n, &fed);
  CHECK(fed.packets == 1 && dec.counters().oversize_frames == 1);
  // encode_frame needs room for every byte, the delimiter included.
  CHECK(encode_frame(static_cast<MsgType>(0x3E), 1, payload, kMaxPayload, frame, n - 1) == 0);
  CHECK(encode_frame(MsgType::Log, 1, payload, kMaxPayload + 1, frame, sizeof frame) == 0);
}

TEST(decoded_packet_over_512_bytes_is_oversize) {
  // 515 COBS bytes of 0x01 decode to 514 zeros: fits the frame limit, not the packet limit.
  FrameDecoder dec;
  Fed fed;
  std::uint8_t ones[kMaxEncoded + 1];
  std::memset(ones, 0x01, sizeof ones);
  ones[kMaxEncoded] = 0;
  feed(dec, ones, sizeof ones, &fed);
  CHECK(fed.packets == 0 && dec.counters().oversize_frames == 1 && error_total(dec.counters()) == 1);
}

TEST(encode_frame_needs_room) {
  const std::uint8_t payload[2] = {0x04, 0x04};
  std::uint8_t out[kMaxFrame];
  const std::size_t n = encode_frame(MsgType::Ack, 4, payload, 2, out, sizeof out);
  CHECK(n == 9 && out[n - 1] == 0);
  for (std::size_t cap = 0; cap < n; ++cap) {
    CHECK(encode_frame(MsgType::Ack, 4, payload, 2, out, cap) == 0);
  }
  CHECK(encode_frame(MsgType::Ack, 4, payload, 2, out, n) == n);
  CHECK(encode_frame(MsgType::Ack, 4, nullptr, 2, out, sizeof out) == 0);
  CHECK(encode_frame(MsgType::Hello, 4, nullptr, 0, out, sizeof out) == 7);
}

// --- messages ---------------------------------------------------------------------------
template <class T>
void round_trip(const T& msg, std::uint8_t seq) {
  std::uint8_t frame[kMaxFrame];
  const std::size_t n = encode_message(msg, seq, frame, sizeof frame);
  CHECK(n > 0 && n <= kMaxFrame && frame[n - 1] == 0 && std::memchr(frame, 0, n - 1) == nullptr);
  FrameDecoder dec;
  Fed fed;
  feed(dec, frame, n, &fed);
  CHECK(fed.packets == 1 && fed.last.type == T::kType && fed.last.seq == seq);
  T got{};
  CHECK(decode(fed.last.payload, fed.last.len, &got));
  CHECK(equal(got, msg));
}

template <std::size_t N>
void random_fill(double (&v)[N], Rng& rng) {
  for (double& x : v) x = rng.real();
}

void random_text(char* s, std::size_t cap, Rng& rng) {
  const std::size_t n = rng.below(static_cast<std::uint32_t>(cap + 1));
  for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<char>(32 + rng.below(95));
  s[n] = '\0';
}

TEST(round_trip_every_type) {
  Rng rng(42);
  for (int trial = 0; trial < 200; ++trial) {
    const std::uint8_t seq = rng.byte();
    round_trip(Hello{}, seq);
    round_trip(Start{}, seq);
    round_trip(Stop{}, seq);
    round_trip(Estop{}, seq);
    round_trip(GetFaults{}, seq);
    round_trip(Reset{}, seq);

    Info info{};
    info.protocol_version = rng.byte();
    info.generator_version = static_cast<std::uint16_t>(rng.next());
    random_text(info.model_name, Info::kModelNameLen, rng);
    info.model_hash = rng.next();
    info.nq = rng.byte();
    info.nx = rng.byte();
    info.nu = rng.byte();
    info.horizon_capacity = static_cast<std::uint16_t>(rng.next());
    info.target = rng.byte();
    round_trip(info, seq);

    Configure c{};
    c.controller = rng.byte();
    c.flags = rng.byte();
    c.horizon = static_cast<std::uint16_t>(rng.next());
    c.max_iterations = static_cast<std::uint16_t>(rng.next());
    c.rate_hz = rng.real();
    c.budget_us = static_cast<std::uint32_t>(rng.next());
    c.tolerance = rng.real();
    c.duration_s = rng.real();
    random_fill(c.q_diag, rng);
    random_fill(c.r_diag, rng);
    random_fill(c.p_diag, rng);
    random_fill(c.limits, rng);
    random_fill(c.reference, rng);
    random_fill(c.meas_std, rng);
    random_fill(c.proc_std, rng);
    c.watchdog_s = rng.real();
    round_trip(c, seq);

    Started s{};
    s.controller = rng.byte();
    s.status = rng.byte();
    s.iterations = static_cast<std::uint16_t>(rng.next());
    s.cost = rng.real();
    s.dcost = rng.real();
    s.compute_us = static_cast<std::uint32_t>(rng.next());
    round_trip(s, seq);

    round_trip(Ack{static_cast<MsgType>(rng.byte()), rng.byte()}, seq);

    Measurement m{};
    m.tick = static_cast<std::uint32_t>(rng.next());
    m.time = rng.real();
    m.flags = rng.byte();
    random_fill(m.q, rng);
    round_trip(m, seq);

    round_trip(ReferencePoint{rng.real(), rng.real(), rng.real()}, seq);

    Command cmd{};
    cmd.tick = static_cast<std::uint32_t>(rng.next());
    cmd.mode = rng.byte();
    cmd.flags = rng.byte();
    random_fill(cmd.velocity, rng);
    random_fill(cmd.target, rng);
    round_trip(cmd, seq);

    Telemetry t{};
    t.tick = static_cast<std::uint32_t>(rng.next());
    random_fill(t.estimate, rng);
    t.iterations = static_cast<std::uint16_t>(rng.next());
    t.cost = rng.real();
    t.dcost = rng.real();
    t.solver_status = rng.byte();
    t.measurement_status = rng.byte();
    t.compute_us = static_cast<std::uint32_t>(rng.next());
    t.tick_us = static_cast<std::uint32_t>(rng.next());
    t.budget_us = static_cast<std::uint32_t>(rng.next());
    t.deadline_missed = rng.byte();
    round_trip(t, seq);

    Faults f{};
    std::uint32_t* counters[] = {
        &f.frames_ok, &f.cobs_errors, &f.crc_errors, &f.short_frames, &f.oversize_frames,
        &f.version_errors, &f.unknown_type, &f.bad_length, &f.bad_value, &f.bad_mode,
        &f.rejected_measurements, &f.missing_measurements, &f.watchdog_trips, &f.vi_failures,
        &f.solver_failures, &f.deadline_misses, &f.reference_overflow,
        &f.stack_high_water_bytes, &f.stack_size_bytes};
    for (std::uint32_t* counter : counters) *counter = static_cast<std::uint32_t>(rng.next());
    round_trip(f, seq);

    Log log{};
    log.level = rng.byte();
    random_text(log.text, Log::kMaxText, rng);
    round_trip(log, seq);

    Error e{};
    e.request_type = static_cast<MsgType>(rng.byte());
    e.request_seq = rng.byte();
    e.code = static_cast<ErrorCode>(rng.byte());
    e.field = rng.byte();
    random_text(e.message, Error::kMessageLen, rng);
    round_trip(e, seq);
  }
}

template <class T>
void check_lengths() {
  std::uint8_t payload[kMaxPayload + 1] = {};
  T out{};
  CHECK(decode(payload, T::kSize, &out));
  if (T::kSize > 0) CHECK(!decode(payload, T::kSize - 1, &out));
  CHECK(!decode(payload, T::kSize + 1, &out));
  CHECK(!decode(payload, kMaxPayload, &out));
  T msg{};
  CHECK(encode(msg, payload) == T::kSize);
}

TEST(decode_checks_the_length) {
  check_lengths<Hello>();
  check_lengths<Start>();
  check_lengths<Stop>();
  check_lengths<Estop>();
  check_lengths<GetFaults>();
  check_lengths<Reset>();
  check_lengths<Info>();
  check_lengths<Configure>();
  check_lengths<Started>();
  check_lengths<Ack>();
  check_lengths<Measurement>();
  check_lengths<ReferencePoint>();
  check_lengths<Command>();
  check_lengths<Telemetry>();
  check_lengths<Faults>();
  check_lengths<Error>();
  std::uint8_t payload[Log::kMaxSize + 1] = {1};
  Log log{};
  CHECK(!decode(payload, 0, &log));
  CHECK(decode(payload, 1, &log) && log.level == 1 && log.text[0] == '\0');
  CHECK(decode(payload, Log::kMaxSize, &log));
  CHECK(!decode(payload, Log::kMaxSize + 1, &log));
}

TEST(layout_bytes) {
  // Spot checks of runtime/protocol.md: little-endian integers, binary64, NUL padding.
  std::uint8_t buf[kMaxPayload];
  Command cmd{};
  cmd.tick = 0x01020304u;
  cmd.mode = 3;
  cmd.flags = 6;
  fill(cmd.velocity, {1.5, -2.0});
  fill(cmd.target, {0.25, 4.0});
  CHECK(encode(cmd, buf) == 38);
  const std::uint8_t head[] = {0x04, 0x03, 0x02, 0x01, 0x03, 0x06,
                               0, 0, 0, 0, 0, 0, 0xF8, 0x3F,   // 1.5
                               0, 0, 0, 0, 0, 0, 0x00, 0xC0};  // -2.0
  CHECK(std::memcmp(buf, head, sizeof head) == 0);

  Error e = make_error(MsgType::Configure, 9, ErrorCode::BadValue,
                       static_cast<std::uint8_t>(ConfigureField::RateHz),
                       "rate_hz must be in [1, 200]");
  CHECK(encode(e, buf) == Error::kSize);
  CHECK(buf[0] == 0x02 && buf[1] == 9 && buf[2] == 4 && buf[3] == 4);
  CHECK(std::memcmp(buf + 4, "rate_hz must be in [1, 200]", 27) == 0);
  bool padded = true;
  for (std::size_t i = 4 + 27; i < Error::kSize; ++i) padded = padded && buf[i] == 0;
  CHECK(padded);

  Info info{};
  std::memset(info.model_name, 'x', sizeof info.model_name);  // 17 chars, no NUL
  info.model_hash = 0x1122334455667788ull;
  CHECK(encode(info, buf) == Info::kSize);
  CHECK(buf[3] == 'x' && buf[18] == 'x' && buf[19] == 0x88 && buf[26] == 0x11);
  Info back{};
  CHECK(decode(buf, Info::kSize, &back) && std::strlen(back.model_name) == 16);
}

TEST(log_text_length) {
  std::uint8_t buf[kMaxPayload];
  Log log{};
  log.level = 2;
  std::memset(log.text, 'y', sizeof log.text);  // no NUL at all: at most 120 are sent
  CHECK(encode(log, buf) == Log::kMaxSize);
  Log back{};
  CHECK(decode(buf, Log::kMaxSize, &back) && std::strlen(back.text) == Log::kMaxText);
  // A NUL inside the text ends it on the receiving side.
  const std::uint8_t padded[] = {0, 'a', 'b', 0, 0};
  CHECK(decode(padded, sizeof padded, &back) && std::strcmp(back.text, "ab") == 0);
  const Log cut = make_log(LogLevel::Info,
                           "0123456789012345678901234567890123456789012345678901234567890123456789"
                           "0123456789012345678901234567890123456789012345678901234567890123456789");
  CHECK(std::strlen(cut.text) == Log::kMaxText);
  const Error e = make_error(MsgType::Start, 1, ErrorCode::BadMode, kNoField,
                             "0123456789012345678901234567890123456789012345678901234567890123");
  CHECK(std::strlen(e.message) == Error::kMessageLen);
  CHECK(make_log(LogLevel::Info, nullptr).text[0] == '\0');
}

TEST(make_info_uses_the_generated_model) {
  const Info info = make_info(48, 0);
  CHECK(info.protocol_version == kVersion);
  CHECK(info.generator_version == CRANE_GENERATOR_VERSION);
  CHECK(std::strcmp(info.model_name, CRANE_MODEL_NAME) == 0);
  CHECK(info.model_hash == CRANE_MODEL_HASH_U64);
  CHECK(info.nq == CRANE_NQ && info.nx == CRANE_NX && info.nu == CRANE_NU);
  CHECK(info.horizon_capacity == 48 && info.target == 0);
}

TEST(names) {
  CHECK(std::strcmp(to_string(ErrorCode::BadLength), "bad_length") == 0);
  CHECK(std::strcmp(to_string(ErrorCode::OverCapacity), "over_capacity") == 0);
  CHECK(std::strcmp(to_string(static_cast<ErrorCode>(99)), "unknown") == 0);
  CHECK(std::strcmp(to_string(MsgType::ReferencePoint), "REFERENCE_POINT") == 0);
  CHECK(std::strcmp(to_string(static_cast<MsgType>(0x3E)), "UNKNOWN") == 0);
  CHECK(kMaxPacket == 512 && kMaxPayload == 507 && kMaxEncoded == 515 && kMaxFrame == 516);
}

VIRHC_TEST_MAIN
