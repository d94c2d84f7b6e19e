/**
 * @file test_protocol.cpp
 * @brief The firmware's protocol codec (runtime/protocol/) against the vectors shared with
 * the Python codec (runtime/protocol/protocol_vectors.txt, read at run time relative to the
 * working directory, which ctest sets to the source root) and runtime/protocol.md.
 *
 * No expected value is written out here: a good vector is decoded by the generated decoder
 * of its type (chosen through VIRHC_PROTO_MESSAGES), its to_text() form is compared with the
 * file's `= name ...` line (written by virhc/host/protocol.py message_text()), and it re-encodes
 * to the same frame. The validate() tests derive their edge values from the generated range
 * constants, flag masks and is_<enum>() predicates.
 */
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <limits>

#include "check.hpp"
#include "protocol/cobs.hpp"
#include "protocol/crc16.hpp"
#include "protocol/frame.hpp"
#include "protocol/wire.hpp"
#include "message_text.hpp"
#include "messages.hpp"

using namespace virhc::proto;

namespace {

// --- the catalog, generically --------------------------------------------------------------
/** What a receiver that accepts every catalog type counts for a CRC-good packet ("" = decodes). */
const char* generic_verdict(const Packet& p) {
  if (p.version != kVersion) return "version_errors";
  const char* verdict = "unknown_type";
  visit_message(p.type, [&](auto tag) {
    typename decltype(tag)::type m;
    verdict = decode(p.payload, p.len, &m) ? "" : "bad_length";
  });
  return verdict;
}

/** The same for the firmware, which accepts only the host -> device types (is_request). */
const char* device_verdict(const Packet& p) {
  if (p.version != kVersion) return "version_errors";
  if (!is_request(p.type)) return "unknown_type";
  return generic_verdict(p);
}

bool starts_with(const char* s, const char* prefix) { return std::strncmp(s, prefix, std::strlen(prefix)) == 0; }
bool same(const char* a, const char* b) { return std::strcmp(a, b) == 0; }

// --- the vector file ------------------------------------------------------------------------
struct Vector {
  char name[64];
  char message[32];  // catalog name of a good / refuse_ vector, else ""
  char expect[32];   // "expect" of reject_ / bad_ vectors
  char device[32];   // "device" of reject_ vectors
  int seq = -1;
  int refuse = -1;   // "refuse": {"field": N} of refuse_ vectors
  bool has_text = false;
  char text[4096];   // the `= name ...` line without "= name "
  std::uint8_t frame[2 * kMaxFrame];  // the oversize vectors run past the longest frame
  std::size_t len = 0;
  bool exercised = false;
};

constexpr std::size_t kMaxVectors = 96;
Vector g_vectors[kMaxVectors];
std::size_t g_count = 0;

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

void json_string(const char* line, const char* key, char* out, std::size_t cap) {
  out[0] = '\0';
  const char* at = std::strstr(line, key);  // top-level keys come before "fields"
  if (!at) return;
  at += std::strlen(key);
  std::size_t n = 0;
  while (*at && *at != '"' && n + 1 < cap) out[n++] = *at++;
  out[n] = '\0';
}

int json_int(const char* line, const char* key) {
  const char* at = std::strstr(line, key);
  return at ? std::atoi(at + std::strlen(key)) : -1;
}

bool load_vectors_once() {
  std::FILE* f = std::fopen("runtime/protocol/protocol_vectors.txt", "r");
  if (!f) {
    std::printf("  cannot open runtime/protocol/protocol_vectors.txt (run from the source root)\n");
    return false;
  }
  static char line[16384];
  static char comment[16384];
  comment[0] = '\0';
  while (std::fgets(line, sizeof line, f)) {
    std::size_t n = std::strlen(line);
    while (n > 0 && (line[n - 1] == '\n' || line[n - 1] == '\r')) line[--n] = '\0';
    if (n == 0) continue;
    if (starts_with(line, "# {")) {
      std::memcpy(comment, line, n + 1);
      continue;
    }
    if (line[0] == '#') continue;
    if (starts_with(line, "= ")) {  // the text form of the vector just read
      Vector* v = g_count ? &g_vectors[g_count - 1] : nullptr;
      const char* name = line + 2;
      const char* space = std::strchr(name, ' ');
      const std::size_t name_len = space ? static_cast<std::size_t>(space - name) : std::strlen(name);
      CHECK(v && !v->has_text && std::strlen(v->name) == name_len && std::strncmp(v->name, name, name_len) == 0);
      if (!v) continue;
      v->has_text = true;
      std::snprintf(v->text, sizeof v->text, "%s", space ? space + 1 : "");
      continue;
    }
    CHECK(g_count < kMaxVectors);
    if (g_count == kMaxVectors) break;
    Vector& v = g_vectors[g_count];
    const char* space = std::strchr(line, ' ');
    if (!space || static_cast<std::size_t>(space - line) >= sizeof v.name) {
      std::printf("  unreadable vector line: %.60s\n", line);
      CHECK(false);
      continue;
    }
    std::memcpy(v.name, line, static_cast<std::size_t>(space - line));
    v.name[space - line] = '\0';
    char described[64];
    json_string(comment, "\"name\": \"", described, sizeof described);
    CHECK(same(described, v.name));  // the comment before a vector describes that vector
    json_string(comment, "\"message\": \"", v.message, sizeof v.message);
    json_string(comment, "\"expect\": \"", v.expect, sizeof v.expect);
    json_string(comment, "\"device\": \"", v.device, sizeof v.device);
    v.seq = json_int(comment, "\"seq\": ");
    v.refuse = json_int(comment, "\"refuse\": {\"field\": ");
    comment[0] = '\0';
    const char* hex = space + 1;
    const std::size_t digits = std::strlen(hex);
    CHECK(digits % 2 == 0 && digits / 2 <= sizeof v.frame);
    for (std::size_t i = 0; i + 1 < digits && v.len < sizeof v.frame; i += 2) {
      const int hi = hex_digit(hex[i]), lo = hex_digit(hex[i + 1]);
      CHECK(hi >= 0 && lo >= 0);
      v.frame[v.len++] = static_cast<std::uint8_t>(hi * 16 + lo);
    }
    ++g_count;
  }
  std::fclose(f);
  return g_count > 0;
}

bool load_vectors() {
  static const bool loaded = load_vectors_once();
  return loaded;
}

enum class Kind { Good, Refuse, Reject, Bad };
Kind kind_of(const Vector& v) {
  if (starts_with(v.name, "bad_")) return Kind::Bad;
  if (starts_with(v.name, "reject_")) return Kind::Reject;
  if (starts_with(v.name, "refuse_")) return Kind::Refuse;
  return Kind::Good;
}
bool carries_message(const Vector& v) { return kind_of(v) == Kind::Good || kind_of(v) == Kind::Refuse; }

Vector* find_vector(const char* name) {
  for (std::size_t i = 0; i < g_count; ++i)
    if (same(g_vectors[i].name, name)) return &g_vectors[i];
  std::printf("  vector %s missing\n", name);
  return nullptr;
}

// --- feeding the frame decoder ----------------------------------------------------------------
std::uint32_t error_total(const LinkCounters& c) {
  return c.cobs_errors + c.crc_errors + c.short_frames + c.oversize_frames;
}

long counter_by_name(const LinkCounters& c, const char* name) {
  if (same(name, "frames_ok")) return c.frames_ok;
  if (same(name, "cobs_errors")) return c.cobs_errors;
  if (same(name, "crc_errors")) return c.crc_errors;
  if (same(name, "short_frames")) return c.short_frames;
  if (same(name, "oversize_frames")) return c.oversize_frames;
  return -1;
}

/** Packets that came out of feed(); the last one is copied (its payload outlives the decoder). */
struct Fed {
  int packets = 0;
  Packet last{};
  std::uint8_t payload[kMaxPayload] = {};
};

void feed(FrameDecoder& dec, const std::uint8_t* data, std::size_t n, Fed* fed) {
  for (std::size_t i = 0; i < n; ++i) {
    if (!dec.push(data[i])) continue;
    ++fed->packets;
    fed->last = dec.packet();
    std::memcpy(fed->payload, dec.packet().payload, dec.packet().len);
    fed->last.payload = fed->payload;
  }
}

/** The one packet of a vector's frame, through a fresh decoder; false (and a check) otherwise. */
bool packet_of(const Vector& v, Fed* fed) {
  FrameDecoder dec;
  feed(dec, v.frame, v.len, fed);
  const bool ok = fed->packets == 1 && dec.counters().frames_ok == 1 && error_total(dec.counters()) == 0;
  if (!ok) std::printf("  vector %s: %d packets\n", v.name, fed->packets);
  CHECK(ok);
  return ok;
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
};

// --- CRC and COBS ---------------------------------------------------------------------------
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
    std::uint8_t enc[16], dec[16];
    const std::size_t n = cobs_encode(c.in, c.in_len, enc, sizeof enc);
    CHECK(n == c.out_len && std::memcmp(enc, c.out, n) == 0);
    std::size_t m = 99;
    CHECK(cobs_decode(c.out, c.out_len, dec, sizeof dec, &m));
    CHECK(m == c.in_len && std::memcmp(dec, c.in, m) == 0);
  }
  // 254 non-zero bytes: one full block, no trailing empty block.
  std::uint8_t in[255], enc[260];
  for (int i = 0; i < 255; ++i) in[i] = static_cast<std::uint8_t>(i + 1);
  CHECK(cobs_encode(in, 254, enc, sizeof enc) == 255 && enc[0] == 0xFF);
  // 255 non-zero bytes (01..FF): FF <01..FE> 02 FF.
  CHECK(cobs_encode(in, 255, enc, sizeof enc) == 257 && enc[0] == 0xFF && enc[255] == 0x02 && enc[256] == 0xFF);
}

TEST(cobs_round_trips) {
  const std::size_t lengths[] = {0, 1, 2, 253, 254, 255, 256, 507, 508, 509, 512, 1000, 1016, 1017,
                                 kMaxPayload, kMaxPayload + 1, kMaxPacket - 1, kMaxPacket,
                                 kMaxPacket + 1, kMaxEncoded, 2000};
  constexpr std::size_t kLongest = 2000;
  Rng rng(1);
  for (std::size_t n : lengths) {
    CHECK(n <= kLongest);
    for (int pattern = 0; pattern < 4; ++pattern) {
      static std::uint8_t in[kLongest], enc[cobs_max_encoded(kLongest)], dec[cobs_max_encoded(kLongest)];
      for (std::size_t i = 0; i < n; ++i) {
        switch (pattern) {
          case 0: in[i] = rng.byte(); break;                                      // random
          case 1: in[i] = rng.below(4) == 0 ? rng.byte() : 0; break;              // zero-heavy
          case 2: in[i] = 0; break;                                               // all zeros
          default: in[i] = static_cast<std::uint8_t>(1 + rng.below(255)); break;  // no zeros
        }
      }
      const std::size_t e = cobs_encode(in, n, enc, sizeof enc);
      CHECK(e >= 1 && e <= cobs_max_encoded(n));
      CHECK(std::memchr(enc, 0, e) == nullptr);
      std::size_t d = 0;
      CHECK(cobs_decode(enc, e, dec, sizeof dec, &d));
      CHECK(d == n && std::memcmp(dec, in, n) == 0);
      CHECK(cobs_decode(enc, e, enc, sizeof enc, &d));  // in place
      CHECK(d == n && std::memcmp(enc, in, n) == 0);
      CHECK(cobs_encode(in, n, dec, sizeof dec) == e);
      CHECK(cobs_encode(in, n, dec, e - 1) == 0);  // one byte short of the need fails cleanly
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
  std::uint8_t noncanonical[257];
  noncanonical[0] = 0xFF;
  for (int i = 1; i <= 254; ++i) noncanonical[i] = static_cast<std::uint8_t>(i);
  noncanonical[255] = 0x01;
  CHECK(cobs_decode(noncanonical, 255, out, sizeof out, &n) && n == 254);
  CHECK(!cobs_decode(noncanonical, 256, out, sizeof out, &n));
  // ... but FF <254 bytes> 01 01 is canonical: 254 bytes and a zero.
  noncanonical[256] = 0x01;
  CHECK(cobs_decode(noncanonical, 257, out, sizeof out, &n) && n == 255 && out[254] == 0);
  const std::uint8_t ok[] = {0x03, 0x11, 0x22, 0x02, 0x33};  // output capacity is respected
  CHECK(!cobs_decode(ok, sizeof ok, out, 3, &n));
  CHECK(cobs_decode(ok, sizeof ok, out, 4, &n) && n == 4);
}

// --- the shared vectors ---------------------------------------------------------------------
TEST(vectors_file_loads) {
  CHECK(load_vectors());
  int kinds[4] = {};
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    ++kinds[static_cast<int>(kind_of(v))];
    CHECK(v.len >= 2 && v.frame[v.len - 1] == 0);
    // Every message vector has its text form; the others have their counters.
    CHECK(carries_message(v) == v.has_text && carries_message(v) == (v.message[0] != '\0'));
    if (kind_of(v) == Kind::Refuse) CHECK(v.refuse >= 0);
    if (kind_of(v) == Kind::Bad) CHECK(counter_by_name(LinkCounters{}, v.expect) >= 0);
    if (kind_of(v) == Kind::Reject) CHECK(v.expect[0] != '\0' && v.device[0] != '\0');
  }
  for (int k : kinds) CHECK(k > 0);
  // Every message type of the catalog has a good vector.
  for_each_message([](auto tag) {
    using T = typename decltype(tag)::type;
    bool found = false;
    for (std::size_t i = 0; i < g_count; ++i)
      found = found || (kind_of(g_vectors[i]) == Kind::Good && same(g_vectors[i].message, to_string(T::kType)));
    if (!found) std::printf("  no good vector of %s\n", to_string(T::kType));
    CHECK(found);
  });
}

/**
 * Decode @p p (the packet of message vector @p v) as T; compare its text form with the
 * file, re-encode it to the same frame, and check validate() for the requests.
 */
template <class T>
void check_message_vector(Vector& v, const Packet& p) {
  static T msg;
  std::memset(static_cast<void*>(&msg), 0xA5, sizeof msg);
  const bool decoded = decode(p.payload, p.len, &msg);
  CHECK(decoded);
  if (!decoded) return;
  static char text[sizeof v.text];
  to_text(msg, text, sizeof text);
  if (!same(text, v.text)) std::printf("  vector %s:\n    C++:  %s\n    file: %s\n", v.name, text, v.text);
  CHECK(same(text, v.text));
  std::uint8_t frame[kMaxFrame];
  const std::size_t n = encode_message(msg, static_cast<std::uint8_t>(v.seq), frame, sizeof frame);
  CHECK(n == v.len && std::memcmp(frame, v.frame, n) == 0);
  if constexpr (T::kValidated) {
    Refusal why;
    const bool valid = validate(msg, &why);
    if (kind_of(v) == Kind::Refuse) {
      CHECK(!valid && why.field == v.refuse && why.message[0] != '\0');
      if (valid || why.field != v.refuse) std::printf("  vector %s: validate() named field %u\n", v.name, why.field);
    } else {
      CHECK(valid);
      if (!valid) std::printf("  vector %s: validate() refused field %u: %s\n", v.name, why.field, why.message);
    }
  } else {
    CHECK(kind_of(v) == Kind::Good);  // only requests are refused
  }
  v.exercised = true;
}

TEST(message_vectors_decode_to_their_text_and_re_encode) {
  if (!load_vectors()) return;
  for (std::size_t i = 0; i < g_count; ++i) {
    Vector& v = g_vectors[i];
    if (!carries_message(v)) continue;
    Fed fed;
    if (!packet_of(v, &fed)) continue;
    const Packet& p = fed.last;
    CHECK(p.version == kVersion && p.seq == v.seq);
    CHECK(same(to_string(p.type), v.message));
    CHECK(std::strcmp(generic_verdict(p), "") == 0);
    const bool known = visit_message(p.type, [&](auto tag) { check_message_vector<typename decltype(tag)::type>(v, p); });
    CHECK(known);
  }
}

TEST(configure_cobs_split_needs_a_full_block) {
  if (!load_vectors()) return;
  const Vector* v = find_vector("configure_cobs_split");
  CHECK(v && v->frame[0] == 0xFF);
}

TEST(reject_vectors_reach_the_message_layer) {
  if (!load_vectors()) return;
  for (std::size_t i = 0; i < g_count; ++i) {
    Vector& v = g_vectors[i];
    if (kind_of(v) != Kind::Reject) continue;
    Fed fed;
    if (!packet_of(v, &fed)) continue;
    const char* generic = generic_verdict(fed.last);
    const char* device = device_verdict(fed.last);
    const bool ok = same(generic, v.expect) && same(device, v.device);
    if (!ok) std::printf("  vector %s: %s / %s, want %s / %s\n", v.name, generic, device, v.expect, v.device);
    CHECK(ok);
    v.exercised = true;
  }
}

TEST(bad_vectors_increment_exactly_their_counter) {
  if (!load_vectors()) return;
  const Vector* hello = find_vector("hello");
  for (std::size_t i = 0; i < g_count; ++i) {
    Vector& v = g_vectors[i];
    if (kind_of(v) != Kind::Bad) continue;
    FrameDecoder dec;
    Fed fed;
    feed(dec, v.frame, v.len, &fed);
    const LinkCounters& c = dec.counters();
    const bool ok = fed.packets == 0 && counter_by_name(c, v.expect) == 1 && error_total(c) == 1 && c.frames_ok == 0;
    if (!ok) std::printf("  in vector %s\n", v.name);
    CHECK(ok);
    if (hello) feed(dec, hello->frame, hello->len, &fed);  // back in sync
    CHECK(fed.packets == 1 && dec.counters().frames_ok == 1);
    v.exercised = true;
  }
}

// --- streaming behaviour ------------------------------------------------------------------------
TEST(resync_after_garbage) {
  if (!load_vectors()) return;
  Rng rng(7);
  FrameDecoder dec;
  Fed fed;
  const std::uint8_t zeros[2] = {0, 0};
  feed(dec, zeros, 2, &fed);  // lone delimiters are ignored
  CHECK(error_total(dec.counters()) == 0);
  std::uint32_t runs = 0, good = 0;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (!carries_message(v)) continue;
    std::uint8_t garbage[40];
    const std::size_t n = 1 + rng.below(39);
    for (std::size_t k = 0; k < n; ++k) garbage[k] = static_cast<std::uint8_t>(1 + rng.below(255));
    garbage[n - 1] = 0;  // garbage ends at its own delimiter
    feed(dec, garbage, n, &fed);
    ++runs;
    const int before = fed.packets;
    feed(dec, v.frame, v.len, &fed);
    CHECK(fed.packets == before + 1 && fed.last.len <= kMaxPayload);
    ++good;
  }
  CHECK(dec.counters().frames_ok == good);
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
  const std::uint8_t zero = 0;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (kind_of(v) == Kind::Bad) continue;
    for (std::size_t byte = 0; byte < v.len; ++byte) {
      for (int bit = 0; bit < 8; ++bit) {
        static std::uint8_t bad[sizeof v.frame];
        std::memcpy(bad, v.frame, v.len);
        bad[byte] = static_cast<std::uint8_t>(bad[byte] ^ (1u << bit));
        FrameDecoder dec;
        Fed fed;
        feed(dec, bad, v.len, &fed);
        feed(dec, &zero, 1, &fed);  // ends the frame even if its delimiter was hit
        const bool rejected = fed.packets == 0 && error_total(dec.counters()) >= 1;
        feed(dec, v.frame, v.len, &fed);  // the original right after it still comes through
        const bool recovered = fed.packets == 1 && dec.counters().frames_ok == 1;
        if (!rejected || !recovered) std::printf("  vector %s byte %zu bit %d\n", v.name, byte, bit);
        CHECK(rejected && recovered);
        ++flips;
      }
    }
  }
  CHECK(flips > 1000);
}

TEST(truncated_frames_are_rejected) {
  if (!load_vectors()) return;
  const std::uint8_t zero = 0;
  for (std::size_t i = 0; i < g_count; ++i) {
    const Vector& v = g_vectors[i];
    if (kind_of(v) == Kind::Bad) continue;
    for (std::size_t cut = 1; cut + 1 < v.len; ++cut) {
      FrameDecoder dec;
      Fed fed;
      feed(dec, v.frame, cut, &fed);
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
  // A kMaxPacket-byte packet without any zero (CRC included) has the longest frame, kMaxFrame bytes.
  const MsgType unknown = static_cast<MsgType>(0x3E);
  CHECK(!visit_message(unknown, [](auto) {}));
  std::uint8_t payload[kMaxPayload];
  std::memset(payload, 0x5A, sizeof payload);
  std::uint8_t frame[kMaxFrame + 1];
  std::size_t n = 0;
  for (int last = 1; last < 256 && n != kMaxFrame; ++last) {
    payload[kMaxPayload - 1] = static_cast<std::uint8_t>(last);
    n = encode_frame(unknown, 1, payload, kMaxPayload, frame, sizeof frame);
  }
  CHECK(n == kMaxFrame);
  FrameDecoder dec;
  Fed fed;
  feed(dec, frame, n, &fed);
  CHECK(fed.packets == 1 && fed.last.len == kMaxPayload);
  CHECK(std::memcmp(fed.last.payload, payload, kMaxPayload) == 0);
  CHECK(same(generic_verdict(fed.last), "unknown_type"));
  const std::uint8_t extra = 0x01;
  feed(dec, &extra, 1, &fed);
  feed(dec, frame, n, &fed);
  CHECK(fed.packets == 1 && dec.counters().oversize_frames == 1);
  CHECK(encode_frame(unknown, 1, payload, kMaxPayload, frame, n - 1) == 0);  // the delimiter needs room too
  CHECK(encode_frame(MsgType::Log, 1, payload, kMaxPayload + 1, frame, sizeof frame) == 0);
}

TEST(decoded_packet_over_kmaxpacket_is_oversize) {
  // kMaxEncoded COBS bytes of 0x01 decode to kMaxEncoded - 1 zeros: fits the frame limit, not
  // the packet limit.
  FrameDecoder dec;
  Fed fed;
  std::uint8_t ones[kMaxEncoded + 1];
  std::memset(ones, 0x01, sizeof ones);
  ones[kMaxEncoded] = 0;
  feed(dec, ones, sizeof ones, &fed);
  CHECK(fed.packets == 0 && dec.counters().oversize_frames == 1 && error_total(dec.counters()) == 1);
}

TEST(short_decoder_returns_only_short_packets_and_keeps_in_step) {
  // The firmware's ESTOP look-ahead: an ESTOP behind a CONFIGURE (longer than it holds),
  // behind oversize junk and a 6-byte packet, is still found; the others are oversize to it.
  BasicFrameDecoder<kMinPacket + Estop::kSize> ahead;
  static_assert(sizeof ahead < 128, "the look-ahead holds one short frame, not a protocol frame");
  std::uint8_t stream[3 * kMaxFrame];
  std::size_t n = 0;
  const Vector* v = find_vector("configure");
  if (!v) return;
  std::memcpy(stream + n, v->frame, v->len);
  n += v->len;
  const std::uint8_t one = 0x7F;
  n += encode_frame(MsgType::Reset, 3, &one, 1, stream + n, sizeof stream - n);  // 6 bytes: too long
  n += encode_frame(MsgType::Estop, 9, nullptr, 0, stream + n, sizeof stream - n);
  int found = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!ahead.push(stream[i])) continue;
    ++found;
    CHECK(ahead.packet().type == MsgType::Estop && ahead.packet().seq == 9 && ahead.packet().len == 0);
  }
  CHECK(found == 1 && ahead.counters().frames_ok == 1 && ahead.counters().oversize_frames == 2);
}

TEST(encode_frame_needs_room) {
  const std::uint8_t payload[2] = {0x04, 0x04};
  std::uint8_t out[kMaxFrame];
  const std::size_t n = encode_frame(MsgType::Ack, 4, payload, 2, out, sizeof out);
  CHECK(n == kMinPacket + 2 + 2 && out[n - 1] == 0);  // + 1 COBS code byte + the delimiter
  for (std::size_t cap = 0; cap < n; ++cap) CHECK(encode_frame(MsgType::Ack, 4, payload, 2, out, cap) == 0);
  CHECK(encode_frame(MsgType::Ack, 4, payload, 2, out, n) == n);
  CHECK(encode_frame(MsgType::Ack, 4, nullptr, 2, out, sizeof out) == 0);
  CHECK(encode_frame(MsgType::Hello, 4, nullptr, 0, out, sizeof out) == kMinPacket + 2);
}

// --- every message type ------------------------------------------------------------------------
TEST(decoders_accept_exactly_their_lengths) {
  for_each_message([](auto tag) {
    using T = typename decltype(tag)::type;
    static std::uint8_t payload[kMaxPayload + 1];
    std::memset(payload, 0x31, sizeof payload);  // '1': a valid byte for every field type
    T m;
    for (std::size_t len = 0; len <= kMaxPayload; ++len) {
      const bool want = len >= T::kMinSize && len <= T::kMaxSize;
      if (decode(payload, len, &m) != want) std::printf("  %s: length %zu\n", to_string(T::kType), len);
      CHECK(decode(payload, len, &m) == want);
    }
    CHECK(T::kMaxSize <= kMaxPayload);
  });
}

TEST(random_payloads_round_trip_every_type) {
  // decode -> encode -> decode -> encode is a fixed point after the first decode (text
  // fields lose what follows a NUL), and encode_message frames the same payload.
  Rng rng(42);
  for (int trial = 0; trial < 300; ++trial) {
    for_each_message([&](auto tag) {
      using T = typename decltype(tag)::type;
      std::uint8_t payload[kMaxPayload], again[kMaxPayload], third[kMaxPayload];
      const std::size_t len = T::kMinSize + rng.below(static_cast<std::uint32_t>(T::kMaxSize - T::kMinSize + 1));
      for (std::size_t i = 0; i < len; ++i) payload[i] = rng.below(8) == 0 ? 0 : rng.byte();
      static T a, b;
      CHECK(decode(payload, len, &a));
      const std::size_t n = encode(a, again);
      CHECK(n >= T::kMinSize && n <= len);
      CHECK(decode(again, n, &b) && encode(b, third) == n && std::memcmp(again, third, n) == 0);
      static char ta[4096], tb[4096];
      to_text(a, ta, sizeof ta);
      to_text(b, tb, sizeof tb);
      CHECK(same(ta, tb));
      std::uint8_t frame[kMaxFrame];
      const std::uint8_t seq = rng.byte();
      const std::size_t fn = encode_message(a, seq, frame, sizeof frame);
      FrameDecoder dec;
      Fed fed;
      feed(dec, frame, fn, &fed);
      CHECK(fed.packets == 1 && fed.last.type == T::kType && fed.last.seq == seq && fed.last.len == n &&
            std::memcmp(fed.last.payload, again, n) == 0);
    });
  }
}

TEST(text_fields_are_cut_and_padded) {
  std::uint8_t buf[kMaxPayload];
  Log log{};
  log.level = 2;
  std::memset(log.text, 'y', sizeof log.text);  // no NUL at all: at most kTextLen are sent
  CHECK(encode(log, buf) == Log::kMaxSize);
  Log back{};
  CHECK(decode(buf, Log::kMaxSize, &back) && std::strlen(back.text) == Log::kTextLen);
  const std::uint8_t padded[] = {0, 'a', 'b', 0, 'c'};  // a NUL inside the text ends it
  CHECK(decode(padded, sizeof padded, &back) && same(back.text, "ab") && back.text[3] == '\0');
  Error e{};
  copy_text(e.message, Error::kMessageLen, "0123456789012345678901234567890123456789012345678901234567890");
  CHECK(std::strlen(e.message) == Error::kMessageLen);
  CHECK(encode(e, buf) == Error::kSize);
  copy_text(e.message, Error::kMessageLen, "ab");
  CHECK(encode(e, buf) == Error::kSize && buf[Error::kSize - Error::kMessageLen + 2] == 0 && buf[Error::kSize - 1] == 0);
  copy_text(e.message, Error::kMessageLen, nullptr);
  CHECK(e.message[0] == '\0');
}

// --- validate() -------------------------------------------------------------------------------
/** A message of type T from the named good vector (the test's valid starting point). */
template <class T>
bool message_from(const char* name, T* out) {
  if (!load_vectors()) return false;
  const Vector* v = find_vector(name);
  Fed fed;
  if (!v || !packet_of(*v, &fed)) return false;
  const bool ok = fed.last.type == T::kType && decode(fed.last.payload, fed.last.len, out);
  CHECK(ok);
  Refusal why;
  CHECK(ok && validate(*out, &why));
  return ok;
}

/** validate(@p m) accepts (@p field == kNoField) or refuses naming exactly @p field. */
template <class T, class Field>
bool verdict_is(const T& m, Field field) {
  Refusal why;
  const bool valid = validate(m, &why);
  const std::uint8_t want = static_cast<std::uint8_t>(field);
  const bool ok = want == kNoField ? valid : (!valid && why.field == want && why.message[0] != '\0');
  if (!ok) std::printf("  %s: validate() %s field %u, want %u\n", to_string(T::kType), valid ? "accepted" : "refused",
                       why.field, want);
  return ok;
}
constexpr std::uint8_t kAccepted = kNoField;

/** One scalar field with generated range constants. */
template <class T>
struct ScalarRange {
  const char* name;
  std::uint8_t field;
  double T::*member;
  double lo, hi;
  bool lo_open, hi_open;
};
#define VIRHC_RANGE(Msg, Name, member)                                                       \
  ScalarRange<Msg> {                                                                         \
    #member, static_cast<std::uint8_t>(Msg##Field::Name), &Msg::member, k##Msg##Name##Min,   \
        k##Msg##Name##Max, k##Msg##Name##MinOpen, k##Msg##Name##MaxOpen                      \
  }

/** NaN, infinities, each bound, one ulp outside and one ulp inside it. */
template <class T, std::size_t N>
void check_ranges(const T& base, const ScalarRange<T> (&ranges)[N]) {
  const double inf = std::numeric_limits<double>::infinity();
  for (const ScalarRange<T>& r : ranges) {
    CHECK(r.lo < r.hi);
    const struct {
      double value;
      bool accepted;
    } probes[] = {
        {std::numeric_limits<double>::quiet_NaN(), false},
        {-std::numeric_limits<double>::quiet_NaN(), false},
        {inf, false},
        {-inf, false},
        {std::nextafter(r.lo, -inf), false},
        {r.lo, !r.lo_open},
        {std::nextafter(r.lo, inf), true},
        {0.5 * (r.lo + r.hi), true},
        {std::nextafter(r.hi, -inf), true},
        {r.hi, !r.hi_open},
        {std::nextafter(r.hi, inf), false},
    };
    for (const auto& probe : probes) {
      T m = base;
      m.*r.member = probe.value;
      const bool ok = verdict_is(m, probe.accepted ? kAccepted : r.field);
      if (!ok) std::printf("    %s = %.17g\n", r.name, probe.value);
      CHECK(ok);
    }
  }
}

TEST(validate_configure_scalar_ranges) {
  Configure base;
  if (!message_from("configure", &base)) return;
  const ScalarRange<Configure> ranges[] = {
      VIRHC_RANGE(Configure, RateHz, rate_hz), VIRHC_RANGE(Configure, Tolerance, tolerance),
      VIRHC_RANGE(Configure, DurationS, duration_s), VIRHC_RANGE(Configure, WatchdogS, watchdog_s)};
  check_ranges(base, ranges);
}

TEST(validate_reference_point_ranges) {
  ReferencePoint base;
  if (!message_from("reference_point", &base)) return;
  const ScalarRange<ReferencePoint> ranges[] = {VIRHC_RANGE(ReferencePoint, Time, time)};
  check_ranges(base, ranges);
  // Every element of y: within +-workspace_m, NaN and infinities refused, naming y.
  for (std::size_t i = 0; i < kNy; ++i) {
    for (double bad : {std::nextafter(kWorkspaceM, 1e300), -std::nextafter(kWorkspaceM, 1e300),
                       std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      ReferencePoint m = base;
      m.y[i] = bad;
      CHECK(verdict_is(m, ReferencePointField::Y));
    }
    for (double good : {kWorkspaceM, -kWorkspaceM}) {
      ReferencePoint m = base;
      m.y[i] = good;
      CHECK(verdict_is(m, kAccepted));
    }
  }
}

TEST(validate_configure_refuses_nan_in_every_real_field) {
  Configure base;
  if (!message_from("configure", &base)) return;
  struct Reals {
    ConfigureField field;
    double* first;
    std::size_t count;
  };
  Configure m = base;
#define VIRHC_REALS(Name, member) Reals{ConfigureField::Name, &m.member, 1}
#define VIRHC_ARRAY(Name, member) Reals{ConfigureField::Name, m.member, sizeof m.member / sizeof m.member[0]}
  const Reals reals[] = {VIRHC_REALS(RateHz, rate_hz),  VIRHC_REALS(Tolerance, tolerance),
                         VIRHC_REALS(DurationS, duration_s), VIRHC_ARRAY(QDiag, q_diag),
                         VIRHC_ARRAY(RDiag, r_diag),     VIRHC_ARRAY(PDiag, p_diag),
                         VIRHC_ARRAY(Limits, limits),    VIRHC_ARRAY(Reference, reference),
                         VIRHC_ARRAY(MeasStd, meas_std), VIRHC_ARRAY(ProcStd, proc_std),
                         VIRHC_REALS(WatchdogS, watchdog_s), VIRHC_ARRAY(Params, params),
                         VIRHC_ARRAY(ServoTau, servo_tau), VIRHC_REALS(LatencyS, latency_s),
                         VIRHC_ARRAY(AccelMax, accel_max), VIRHC_ARRAY(YWeight, y_weight),
                         VIRHC_ARRAY(YWeightTerminal, y_weight_terminal)};
#undef VIRHC_REALS
#undef VIRHC_ARRAY
  std::size_t slots = 0;
  for (const Reals& r : reals) {
    for (std::size_t i = 0; i < r.count; ++i, ++slots) {
      const double saved = r.first[i];
      for (double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                         -std::numeric_limits<double>::infinity()}) {
        r.first[i] = bad;
        const bool ok = verdict_is(m, r.field);
        if (!ok) std::printf("    field %u element %zu = %g\n", static_cast<unsigned>(r.field), i, bad);
        CHECK(ok);
      }
      r.first[i] = saved;
    }
  }
  // Every double of the payload is one of these slots: 8 bytes each, the rest integers.
  // (controller, flags, horizon, max_iterations, budget_us, substeps)
  CHECK(Configure::kSize == 8 * slots + 1 + 1 + 2 + 2 + 4 + 1);
  CHECK(verdict_is(m, kAccepted));
}

TEST(validate_names_the_first_failing_field_in_wire_order) {
  Configure base;
  if (!message_from("configure", &base)) return;
  Configure m = base;
  m.watchdog_s = std::numeric_limits<double>::quiet_NaN();
  CHECK(verdict_is(m, ConfigureField::WatchdogS));
  m.meas_std[0] = -1.0;
  CHECK(verdict_is(m, ConfigureField::MeasStd));
  m.rate_hz = std::nextafter(kConfigureRateHzMax, 1e300);
  CHECK(verdict_is(m, ConfigureField::RateHz));
  m.flags = static_cast<std::uint8_t>(~kConfigureFlagsMask);
  CHECK(verdict_is(m, ConfigureField::Flags));
  m.controller = 0xFF;
  CHECK(verdict_is(m, ConfigureField::Controller));
  ReferencePoint rp;
  if (!message_from("reference_point", &rp)) return;
  rp.y[kNy - 1] = rp.y[0] = kWorkspaceM * 2;
  CHECK(verdict_is(rp, ReferencePointField::Y));
}

template <class T, class Field>
void check_flag_bits(const T& base, std::uint8_t T::*flags, std::uint8_t mask, Field field) {
  CHECK(mask != 0);
  for (int bits = 0; bits < 256; ++bits) {
    T m = base;
    m.*flags = static_cast<std::uint8_t>(bits);
    const bool reserved = (bits & ~mask) != 0;
    const bool ok = verdict_is(m, reserved ? static_cast<std::uint8_t>(field) : kAccepted);
    if (!ok) std::printf("    flags = 0x%02x\n", bits);
    CHECK(ok);
  }
}

TEST(validate_refuses_reserved_flag_bits) {
  Configure c;
  if (message_from("configure", &c))
    check_flag_bits(c, &Configure::flags, kConfigureFlagsMask, ConfigureField::Flags);
  Measurement m;
  if (message_from("measurement", &m))
    check_flag_bits(m, &Measurement::flags, kMeasurementFlagsMask, MeasurementField::Flags);
}

TEST(validate_refuses_unknown_controller_codes) {
  Configure base;
  if (!message_from("configure", &base)) return;
  int known = 0;
  for (int code = 0; code < 256; ++code) {
    Configure m = base;
    m.controller = static_cast<std::uint8_t>(code);
    known += is_controller(static_cast<std::uint32_t>(code));
    CHECK(verdict_is(m, is_controller(static_cast<std::uint32_t>(code)) ? kAccepted
                                                                          : static_cast<std::uint8_t>(ConfigureField::Controller)));
  }
  CHECK(known >= 5);
}

TEST(measurement_values_are_not_validated) {
  // Only the flags: a NaN or absurd q is the estimator's to reject (TELEMETRY rejected).
  Measurement base;
  if (!message_from("measurement", &base)) return;
  Measurement m = base;
  m.time = std::numeric_limits<double>::quiet_NaN();
  for (double& q : m.q) q = 1e300;
  m.tick = 0xFFFFFFFFu;
  CHECK(verdict_is(m, kAccepted));
}

// --- names ------------------------------------------------------------------------------------
template <class E>
void check_enum_names(bool (*is)(std::uint32_t)) {
  for (std::uint32_t v = 0; v < 256; ++v) CHECK(is(v) == !same(to_string(static_cast<E>(v)), "unknown"));
  CHECK(!is(256) && !is(0xFFFFFFFFu));
}

TEST(names) {
  check_enum_names<ErrorCode>(&is_error_code);
  check_enum_names<Controller>(&is_controller);
  check_enum_names<Mode>(&is_mode);
  check_enum_names<SolverStatus>(&is_solver_status);
  check_enum_names<MeasurementStatus>(&is_measurement_status);
  check_enum_names<StopReason>(&is_stop_reason);
  check_enum_names<LogLevel>(&is_log_level);
  check_enum_names<Target>(&is_target);
  CHECK(same(to_string(ErrorCode::OverCapacity), "over_capacity"));
  // Message types: the catalog's are named, the requests are exactly the 0x01..0x7F ones.
  int types = 0;
  for (int code = 0; code < 256; ++code) {
    const MsgType t = static_cast<MsgType>(code);
    const bool in_catalog = visit_message(t, [](auto) {});
    types += in_catalog;
    CHECK(in_catalog == !same(to_string(t), "UNKNOWN"));
    CHECK(is_request(t) == (in_catalog && code >= 0x01 && code <= 0x7F));
  }
  int listed = 0;
  for_each_message([&](auto) { ++listed; });
  CHECK(types == listed);
  CHECK(kMaxPacket == 1024 && kMaxPayload == 1019 && kMaxEncoded == 1029 && kMaxFrame == 1030);
}

TEST(every_vector_was_exercised) {
  // Last: a vector added to the file that no test above understands fails here.
  if (!load_vectors()) return;
  for (std::size_t i = 0; i < g_count; ++i) {
    if (!g_vectors[i].exercised) std::printf("  vector %s was not exercised\n", g_vectors[i].name);
    CHECK(g_vectors[i].exercised);
  }
}

}  // namespace

VIRHC_TEST_MAIN
