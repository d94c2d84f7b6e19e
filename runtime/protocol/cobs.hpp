/**
 * @file cobs.hpp
 * @brief Consistent Overhead Byte Stuffing: removes every 0x00 from a packet so that
 * 0x00 can delimit frames on the serial line.
 *
 * The encoding is the canonical one (Cheshire & Baker; the Wikipedia reference code):
 * a block of 254 non-zero bytes gets code 0xFF and no implied zero, and no empty block
 * follows a final 0xFF block. The decoder is strict: it accepts exactly the canonical
 * encodings, so every packet has a single wire form and a corrupted code byte cannot
 * decode into the same packet through a second spelling.
 */
#pragma once

#include <cstddef>
#include <cstdint>

namespace virhc::proto {

/** @brief Worst-case COBS size of @p n input bytes (one code byte per started 254-byte run). */
constexpr std::size_t cobs_max_encoded(std::size_t n) { return n + n / 254 + 1; }

/**
 * Incremental COBS encoder writing into a caller-owned buffer, so a frame can be
 * encoded while its header, payload and CRC are produced, without a packet copy.
 */
class CobsEncoder {
 public:
  /** @brief Encode into @p out, which holds @p cap bytes. */
  CobsEncoder(std::uint8_t* out, std::size_t cap);

  /** @brief Append one input byte. */
  void put(std::uint8_t byte);

  /** @brief Close the last block; returns the encoded size, or 0 if it did not fit. */
  std::size_t finish();

 private:
  void open_block();
  void close_block();

  std::uint8_t* out_;
  std::size_t cap_;
  std::size_t size_ = 0;
  std::size_t code_pos_ = 0;  // index of the open block's code byte
  std::uint8_t code_ = 1;     // 1 + data bytes in the open block
  bool open_ = false;         // false right after a full (0xFF) block
  bool ok_ = true;
};

/**
 * @brief COBS-encode @p len bytes of @p in into @p out (capacity @p out_cap).
 * @return the encoded size (>= 1; no delimiter is added), or 0 if it does not fit.
 */
std::size_t cobs_encode(const std::uint8_t* in, std::size_t len, std::uint8_t* out,
                        std::size_t out_cap);

/**
 * @brief Decode one COBS frame (without its delimiter) of @p len bytes into @p out.
 *
 * @p out may equal @p in (decoding never writes ahead of reading). Fails on an empty
 * frame, a 0x00 inside the frame, a code that runs past the end, a non-canonical
 * trailing empty block, or output longer than @p out_cap.
 * @return true and the decoded size in @p out_len on success.
 */
bool cobs_decode(const std::uint8_t* in, std::size_t len, std::uint8_t* out, std::size_t out_cap,
                 std::size_t* out_len);

}  // namespace virhc::proto
