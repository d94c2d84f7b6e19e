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
  const std::uint8_t* payload; ///< len bytes, valid until the decoder is given its next byte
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
 * once, and counts everything else. The logic, over the frame buffer BasicFrameDecoder
 * owns: one buffer, decoded in place (COBS never writes ahead of what it reads).
 */
class FrameDecoderBase {
 public:
  /** @brief The last packet for which push() returned true. */
  const Packet& packet() const { return packet_; }

  /** @brief Counters since construction. */
  const LinkCounters& counters() const { return counters_; }

 protected:
  /** @brief push() into @p frame, which holds cobs_max_encoded(@p max_packet) bytes. */
  bool push(std::uint8_t byte, std::uint8_t* frame, std::size_t max_packet);

 private:
  bool end_of_frame(std::uint8_t* frame, std::size_t max_packet);

  std::size_t frame_len_ = 0;  // COBS bytes since the last delimiter
  bool discarding_ = false;    // oversize: drop bytes until the next 0x00
  Packet packet_ = {};
  LinkCounters counters_ = {0, 0, 0, 0, 0};
};

/**
 * A decoder for packets of at most @p MaxPacket bytes, longer ones counted as oversize.
 * Fixed buffer only (cobs_max_encoded(MaxPacket) bytes, all zero at start: .bss), no heap.
 * A smaller MaxPacket than kMaxPacket is for a reader that only looks for short packets
 * (the firmware's ESTOP look-ahead): its counters then differ from the protocol's.
 */
template <std::size_t MaxPacket>
class BasicFrameDecoder : public FrameDecoderBase {
  static_assert(MaxPacket >= kMinPacket && MaxPacket <= kMaxPacket, "a packet is 5..kMaxPacket bytes");

 public:
  /**
   * @brief Consume one byte from the line.
   * @return true when this byte (a 0x00) completed a CRC-good packet, then available
   * from packet() until the next byte is pushed.
   */
  bool push(std::uint8_t byte) { return FrameDecoderBase::push(byte, frame_, MaxPacket); }

 private:
  std::uint8_t frame_[cobs_max_encoded(MaxPacket)] = {};
};

/** The protocol's decoder: every packet of up to kMaxPacket bytes. */
using FrameDecoder = BasicFrameDecoder<kMaxPacket>;

}  // namespace virhc::proto
