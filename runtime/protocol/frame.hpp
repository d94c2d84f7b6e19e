/**
 * @file frame.hpp
 * @brief Packets on the wire: header + payload + CRC-16, COBS-encoded, 0x00-delimited.
 *
 *     packet = version u8 | type u8 | seq u8 | payload[0..kMaxPayload] | crc u16 LE
 *     frame  = COBS(packet) | 0x00
 *
 * The CRC (CRC-16/CCITT-FALSE) covers version..payload. See runtime/protocol.md.
 */
#pragma once

#include <cstddef>
#include <cstdint>

#include "cobs.hpp"
#include "protocol_enums.hpp"

namespace virhc::proto {

/** Largest COBS encoding of a kMaxPacket packet (delimiter not included). */
constexpr std::size_t kMaxEncoded = cobs_max_encoded(kMaxPacket);
/** Largest frame on the wire: kMaxEncoded plus the 0x00 delimiter. */
constexpr std::size_t kMaxFrame = kMaxEncoded + 1;
static_assert(kMaxEncoded == 1029, "1024 bytes need at most 5 COBS code bytes (protocol.md section 3)");

/** A received packet whose CRC was good; the payload points into the decoder. */
struct Packet {
  std::uint8_t version;        ///< not checked by the decoder: the caller replies bad_version
  MsgType type;                ///< any byte value; the caller replies unknown_type
  std::uint8_t seq;            ///< echoed by the reply
  const std::uint8_t* payload; ///< len bytes, valid until the next 0x00 is pushed
  std::size_t len;             ///< payload length, 0..kMaxPayload
};

/**
 * Link-level counters. Every run of bytes the decoder discards is counted in exactly
 * one of the error counters; every packet it returns is counted in frames_ok.
 */
struct LinkCounters {
  std::uint32_t frames_ok;        ///< CRC-good packets returned by push()
  std::uint32_t cobs_errors;      ///< frames that are not a canonical COBS encoding
  std::uint32_t crc_errors;       ///< packets whose CRC does not match
  std::uint32_t short_frames;     ///< packets shorter than header + CRC (5 bytes)
  std::uint32_t oversize_frames;  ///< frames longer than kMaxEncoded, or packets over kMaxPacket
};

/**
 * @brief Build the frame for one packet into @p out (capacity @p out_cap).
 * @return bytes written including the trailing 0x00, or 0 if @p len > kMaxPayload or the
 * frame does not fit (kMaxFrame bytes always suffice).
 */
std::size_t encode_frame(MsgType type, std::uint8_t seq, const std::uint8_t* payload,
                         std::size_t len, std::uint8_t* out, std::size_t out_cap);

/**
 * @brief As encode_frame, with an explicit version byte (for tests and future versions).
 */
std::size_t encode_frame_version(std::uint8_t version, MsgType type, std::uint8_t seq,
                                 const std::uint8_t* payload, std::size_t len, std::uint8_t* out,
                                 std::size_t out_cap);

/**
 * Streaming frame decoder: feed it every received byte; it returns each CRC-good packet
 * once, and counts everything else. Fixed buffers only (2 x kMaxEncoded bytes), no heap.
 */
class FrameDecoder {
 public:
  /**
   * @brief Consume one byte from the line.
   * @return true when this byte (a 0x00) completed a CRC-good packet, then available
   * from packet() until the next 0x00 is pushed.
   */
  bool push(std::uint8_t byte);

  /** @brief The last packet for which push() returned true. */
  const Packet& packet() const { return packet_; }

  /** @brief Counters since construction. */
  const LinkCounters& counters() const { return counters_; }

 private:
  bool end_of_frame();

  std::uint8_t frame_[kMaxEncoded] = {};   // COBS bytes since the last delimiter
  std::uint8_t decoded_[kMaxEncoded] = {}; // decoded packet; a frame never decodes longer
  std::size_t frame_len_ = 0;
  bool discarding_ = false;                // oversize: drop bytes until the next 0x00
  Packet packet_ = {kVersion, MsgType::Hello, 0, decoded_, 0};
  LinkCounters counters_ = {0, 0, 0, 0, 0};
};

}  // namespace virhc::proto
