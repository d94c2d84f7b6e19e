// fuzz_decoders: arbitrary bytes through proto::FrameDecoder and every generated message
// decoder (all of VIRHC_PROTO_MESSAGES, so a message added to the catalog is fuzzed too).
//
// Invariants (runtime/protocol.md sections 3, 4, 7, 8):
//  * the streaming decoder agrees with an independent model of section 4 written here
//    (COBS canonical form, the rules 0..7 and their counters): each byte increments at
//    most one counter, every discarded run of bytes is counted exactly once, and each
//    returned packet has the bytes the model decoded (length <= kMaxPayload);
//  * every message decoder accepts exactly its lengths (kSize, or kMinSize..kMaxSize);
//    decode -> encode gives the payload back except that bytes behind a text's NUL come
//    back as 0 (and LOG is cut at its NUL), and decode -> encode -> decode -> encode is a
//    fixed point; encode_message -> FrameDecoder gives the packet back;
//  * validate() of every request never crashes, and a refusal names a field index below
//    the message's kFieldCount with a non-empty text; it says the same for the re-decoded
//    message;
//  * COBS: decode(encode(x)) == x for the input itself;
//  * nothing reads out of bounds: every decoder sees a heap copy of exactly len bytes (ASan).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "check.hpp"
#include "protocol/cobs.hpp"
#include "protocol/crc16.hpp"
#include "protocol/frame.hpp"
#include "messages.hpp"

using namespace virhc::proto;

namespace {

// --- an independent model of section 4 ----------------------------------------------------
enum class Outcome { None, Ok, Cobs, Short, Oversize, Crc };

struct ModelDecoder {
  std::vector<std::uint8_t> frame;
  bool discarding = false;
  std::vector<std::uint8_t> packet;  // last returned

  // Canonical COBS decode (section 3), straight from the text of the spec.
  static bool cobs(const std::vector<std::uint8_t>& in, std::vector<std::uint8_t>* out) {
    out->clear();
    std::size_t i = 0;
    while (i < in.size()) {
      const std::uint8_t code = in[i++];
      if (code == 0) return false;
      const std::size_t data = code - 1u;
      if (i + data > in.size()) return false;  // a code runs past the end
      out->insert(out->end(), in.begin() + static_cast<std::ptrdiff_t>(i),
                  in.begin() + static_cast<std::ptrdiff_t>(i + data));
      i += data;
      const bool last = i == in.size();
      if (code < 0xFF && !last) out->push_back(0);
      if (code == 0xFF && i + 1 == in.size() && in[i] == 0x01) return false;  // FF <254> 01
    }
    return true;
  }

  Outcome push(std::uint8_t b) {
    if (b != 0) {
      if (discarding) return Outcome::None;
      if (frame.size() == kMaxEncoded) {
        discarding = true;
        frame.clear();
        return Outcome::Oversize;
      }
      frame.push_back(b);
      return Outcome::None;
    }
    if (discarding) {
      discarding = false;
      return Outcome::None;
    }
    if (frame.empty()) return Outcome::None;
    std::vector<std::uint8_t> dec;
    const bool ok = cobs(frame, &dec);
    frame.clear();
    if (!ok) return Outcome::Cobs;
    if (dec.size() < kMinPacket) return Outcome::Short;
    if (dec.size() > kMaxPacket) return Outcome::Oversize;
    std::uint16_t crc = 0xFFFF;  // CRC-16/CCITT-FALSE, bitwise
    for (std::size_t i = 0; i + 2 < dec.size(); ++i) {
      crc = static_cast<std::uint16_t>(crc ^ (dec[i] << 8));
      for (int k = 0; k < 8; ++k)
        crc = static_cast<std::uint16_t>(crc & 0x8000 ? (crc << 1) ^ 0x1021 : crc << 1);
    }
    const std::uint16_t wire = static_cast<std::uint16_t>(dec[dec.size() - 2] | (dec[dec.size() - 1] << 8));
    if (crc != wire) return Outcome::Crc;
    packet = dec;
    return Outcome::Ok;
  }
};

std::uint32_t total(const LinkCounters& c) {
  return c.frames_ok + c.cobs_errors + c.crc_errors + c.short_frames + c.oversize_frames;
}

Outcome changed(const LinkCounters& a, const LinkCounters& b) {
  if (b.frames_ok != a.frames_ok) return Outcome::Ok;
  if (b.cobs_errors != a.cobs_errors) return Outcome::Cobs;
  if (b.crc_errors != a.crc_errors) return Outcome::Crc;
  if (b.short_frames != a.short_frames) return Outcome::Short;
  if (b.oversize_frames != a.oversize_frames) return Outcome::Oversize;
  return Outcome::None;
}

// --- message decoders ----------------------------------------------------------------------
template <class T>
void check_validate(const T& msg, const T& again) {
  if constexpr (T::kValidated) {
    Refusal why, why2;
    const bool ok = validate(msg, &why);
    if (!ok)
      FUZZ_CHECK(why.field < T::kFieldCount && why.message != nullptr && why.message[0] != '\0',
                 "%s: validate() refused field %u of %zu", to_string(T::kType), why.field, T::kFieldCount);
    FUZZ_CHECK(validate(again, &why2) == ok && (ok || why2.field == why.field),
               "%s: validate() differs after a round trip", to_string(T::kType));
  } else {
    (void)msg;
    (void)again;
  }
}

// Decode `len` bytes (a heap copy of exactly that size) as T; on success re-encode, compare,
// validate and frame it. Returns whether T's decoder accepted the bytes.
template <class T>
bool roundtrip(const std::uint8_t* data, std::size_t len) {
  const char* name = to_string(T::kType);
  std::vector<std::uint8_t> copy(data, data + len);  // exact size: ASan sees any overread
  static T msg, again;
  std::memset(static_cast<void*>(&msg), 0xA5, sizeof msg);
  const bool ok = decode(copy.empty() ? nullptr : copy.data(), copy.size(), &msg);
  const bool expect = len >= T::kMinSize && len <= T::kMaxSize;
  FUZZ_CHECK(ok == expect, "decode of %zu bytes as %s returned %d", len, name, ok);
  if (!ok) return false;
  std::uint8_t payload[kMaxPayload];
  std::memset(payload, 0xEE, sizeof payload);
  const std::size_t n = encode(msg, payload);
  // The bytes come back, but for text: after a NUL only zeros (LOG: cut at the NUL).
  FUZZ_CHECK(n >= T::kMinSize && n <= len && (T::kMinSize == T::kMaxSize ? n == len : true),
             "%s: re-encoded %zu bytes from %zu", name, n, len);
  for (std::size_t i = 0; i < n; ++i)
    FUZZ_CHECK(payload[i] == data[i] || payload[i] == 0, "%s: re-encoded byte %zu is 0x%02x, was 0x%02x", name, i,
               payload[i], data[i]);
  if (n < len) FUZZ_CHECK(data[n] == 0, "%s: payload cut at %zu, not at a NUL", name, n);
  // Idempotent from there on.
  FUZZ_CHECK(decode(n ? payload : nullptr, n, &again), "%s: re-encoded payload refused", name);
  std::uint8_t payload2[kMaxPayload];
  FUZZ_CHECK(encode(again, payload2) == n && (n == 0 || std::memcmp(payload, payload2, n) == 0),
             "%s: second round trip differs", name);
  check_validate(msg, again);
  // The frame of the message comes back through a fresh decoder as the same packet.
  std::uint8_t frame[kMaxFrame];
  const std::size_t fn = encode_message(msg, 0x5A, frame, sizeof frame);
  FUZZ_CHECK(fn > 0 && fn <= kMaxFrame, "%s: encode_message gave %zu", name, fn);
  FrameDecoder d;
  bool got = false;
  for (std::size_t i = 0; i < fn; ++i) got = d.push(frame[i]);
  FUZZ_CHECK(got && d.packet().type == T::kType && d.packet().seq == 0x5A && d.packet().version == kVersion &&
                 d.packet().len == n && (n == 0 || std::memcmp(d.packet().payload, payload, n) == 0),
             "%s: encode_message did not decode back", name);
  return true;
}

// Every decoder on one payload; returns how many accepted it.
int decode_all(const std::uint8_t* d, std::size_t n) {
  int accepted = 0;
  for_each_message([&](auto tag) { accepted += roundtrip<typename decltype(tag)::type>(d, n); });
  return accepted;
}

void check_cobs(const std::uint8_t* data, std::size_t size) {
  const std::size_t len = size > kMaxPacket ? kMaxPacket : size;
  std::uint8_t enc[kMaxEncoded + 1];
  const std::size_t n = cobs_encode(data, len, enc, sizeof enc);
  FUZZ_CHECK(n > 0 && n <= cobs_max_encoded(len), "cobs_encode(%zu bytes) gave %zu", len, n);
  for (std::size_t i = 0; i < n; ++i) FUZZ_CHECK(enc[i] != 0, "cobs_encode wrote a 0x00 at %zu", i);
  std::vector<std::uint8_t> in(enc, enc + n), model;
  FUZZ_CHECK(ModelDecoder::cobs(in, &model) && model.size() == len &&
                 (len == 0 || std::memcmp(model.data(), data, len) == 0),
             "cobs_encode output is not the canonical encoding");
  std::vector<std::uint8_t> out(kMaxEncoded);
  std::size_t out_len = 0;
  FUZZ_CHECK(cobs_decode(in.data(), in.size(), out.data(), out.size(), &out_len) && out_len == len &&
                 (len == 0 || std::memcmp(out.data(), data, len) == 0),
             "cobs_decode(cobs_encode(x)) != x for %zu bytes", len);
  // The raw input as a COBS frame (no 0x00 inside): agrees with the model.
  std::size_t raw = 0;
  while (raw < size && raw < kMaxEncoded && data[raw] != 0) ++raw;
  std::vector<std::uint8_t> frame(data, data + raw);
  const bool want = ModelDecoder::cobs(frame, &model);
  std::vector<std::uint8_t> dec(kMaxEncoded);
  const bool got = cobs_decode(frame.empty() ? nullptr : frame.data(), frame.size(), dec.data(), dec.size(), &out_len);
  if (raw > 0) {
    FUZZ_CHECK(got == want, "cobs_decode of %zu raw bytes returned %d, the spec says %d", raw, got, want);
    if (got) FUZZ_CHECK(out_len == model.size() && std::memcmp(dec.data(), model.data(), out_len) == 0,
                        "cobs_decode of raw bytes differs from the spec");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FrameDecoder dec;
  // The firmware's ESTOP look-ahead: returns exactly the packets of dec no longer than its own.
  BasicFrameDecoder<kMinPacket + Estop::kSize> lookahead;
  ModelDecoder model;
  for (std::size_t i = 0; i < size; ++i) {
    const LinkCounters before = dec.counters();
    const bool got = dec.push(data[i]);
    const bool seen_ahead = lookahead.push(data[i]);
    FUZZ_CHECK(seen_ahead == (got && dec.packet().len <= Estop::kSize),
               "byte %zu: the look-ahead decoder returned %d, the full one %d", i, seen_ahead, got);
    FUZZ_CHECK(!seen_ahead || (lookahead.packet().len == dec.packet().len &&
                               lookahead.packet().type == dec.packet().type &&
                               lookahead.packet().seq == dec.packet().seq &&
                               lookahead.packet().version == dec.packet().version),
               "byte %zu: the look-ahead decoder's packet differs", i);
    const LinkCounters after = dec.counters();
    const Outcome want = model.push(data[i]);
    FUZZ_CHECK(total(after) - total(before) <= 1, "byte %zu incremented %u counters", i, total(after) - total(before));
    const Outcome seen = changed(before, after);
    FUZZ_CHECK(seen == want, "byte %zu: decoder counted outcome %d, the spec says %d", i, static_cast<int>(seen),
               static_cast<int>(want));
    FUZZ_CHECK(got == (want == Outcome::Ok), "byte %zu: push returned %d", i, got);
    if (!got) continue;
    const Packet& p = dec.packet();
    FUZZ_CHECK(p.len <= kMaxPayload, "packet of %zu payload bytes", p.len);
    FUZZ_CHECK(model.packet.size() == p.len + kMinPacket && p.version == model.packet[0] &&
                   static_cast<std::uint8_t>(p.type) == model.packet[1] && p.seq == model.packet[2] &&
                   (p.len == 0 || std::memcmp(p.payload, model.packet.data() + kHeaderSize, p.len) == 0),
               "returned packet differs from the spec's decoding");
    const int accepted = decode_all(p.payload, p.len);
    (void)accepted;
    // The packet's own frame: the same bytes come back with the same header.
    std::uint8_t frame[kMaxFrame];
    const std::size_t fn = encode_frame_version(p.version, p.type, p.seq, p.payload, p.len, frame, sizeof frame);
    FUZZ_CHECK(fn > 0, "encode_frame_version refused a decoded packet");
    FrameDecoder again;
    bool ok = false;
    for (std::size_t k = 0; k < fn; ++k) ok = again.push(frame[k]);
    FUZZ_CHECK(ok && again.packet().len == p.len && again.packet().version == p.version &&
                   again.packet().type == p.type && again.packet().seq == p.seq &&
                   (p.len == 0 || std::memcmp(again.packet().payload, p.payload, p.len) == 0),
               "re-framed packet did not decode back");
  }
  // Counters account for every frame: the model's outcomes are the decoder's (checked per
  // byte above); and every decoder on the raw input as one payload (any length).
  decode_all(data, size);
  check_cobs(data, size);
  return 0;
}
