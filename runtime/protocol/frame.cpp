#include "frame.hpp"

#include "crc16.hpp"

namespace virhc::proto {

std::size_t encode_frame_version(std::uint8_t version, MsgType type, std::uint8_t seq,
                                 const std::uint8_t* payload, std::size_t len, std::uint8_t* out,
                                 std::size_t out_cap) {
  if (len > kMaxPayload || (len > 0 && payload == nullptr) || out == nullptr) return 0;
  // Header, payload and CRC are streamed through the encoder: no packet-sized copy on
  // the stack next to the caller's payload buffer.
  CobsEncoder enc(out, out_cap);
  std::uint16_t crc = kCrcInit;
  const std::uint8_t header[kHeaderSize] = {version, static_cast<std::uint8_t>(type), seq};
  for (std::uint8_t b : header) {
    crc = crc16_update(crc, b);
    enc.put(b);
  }
  for (std::size_t i = 0; i < len; ++i) {
    crc = crc16_update(crc, payload[i]);
    enc.put(payload[i]);
  }
  enc.put(static_cast<std::uint8_t>(crc & 0xFF));
  enc.put(static_cast<std::uint8_t>(crc >> 8));
  const std::size_t n = enc.finish();
  if (n == 0 || n >= out_cap) return 0;
  out[n] = 0;
  return n + 1;
}

std::size_t encode_frame(MsgType type, std::uint8_t seq, const std::uint8_t* payload,
                         std::size_t len, std::uint8_t* out, std::size_t out_cap) {
  return encode_frame_version(kVersion, type, seq, payload, len, out, out_cap);
}

bool FrameDecoderBase::push(std::uint8_t byte, std::uint8_t* frame, std::size_t max_packet) {
  if (byte != 0) {
    if (discarding_) return false;
    if (frame_len_ == cobs_max_encoded(max_packet)) {
      // No valid frame is this long: count it once, then resynchronise on the next 0x00.
      ++counters_.oversize_frames;
      discarding_ = true;
      frame_len_ = 0;
      return false;
    }
    frame[frame_len_++] = byte;
    return false;
  }
  if (discarding_) {
    discarding_ = false;  // already counted as oversize
    return false;
  }
  if (frame_len_ == 0) return false;  // lone delimiters are allowed to resynchronise
  return end_of_frame(frame, max_packet);
}

bool FrameDecoderBase::end_of_frame(std::uint8_t* frame, std::size_t max_packet) {
  const std::size_t encoded_len = frame_len_;
  frame_len_ = 0;
  std::size_t n = 0;
  // In place: the packet overwrites its own encoding, which is never shorter.
  if (!cobs_decode(frame, encoded_len, frame, encoded_len, &n)) {
    ++counters_.cobs_errors;
    return false;
  }
  if (n < kMinPacket) {
    ++counters_.short_frames;
    return false;
  }
  if (n > max_packet) {
    ++counters_.oversize_frames;
    return false;
  }
  const std::size_t body = n - kCrcSize;
  const std::uint16_t wire_crc =
      static_cast<std::uint16_t>(frame[body] | (static_cast<std::uint16_t>(frame[body + 1]) << 8));
  if (crc16(frame, body) != wire_crc) {
    ++counters_.crc_errors;
    return false;
  }
  ++counters_.frames_ok;
  packet_.version = frame[0];
  packet_.type = static_cast<MsgType>(frame[1]);
  packet_.seq = frame[2];
  packet_.payload = frame + kHeaderSize;
  packet_.len = body - kHeaderSize;
  return true;
}

}  // namespace virhc::proto
