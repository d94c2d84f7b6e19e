#include "cobs.hpp"

namespace virhc::proto {

CobsEncoder::CobsEncoder(std::uint8_t* out, std::size_t cap) : out_(out), cap_(cap) {
  // Every encoding starts with a block, even that of an empty input ("01").
  open_block();
}

void CobsEncoder::open_block() {
  code_pos_ = size_;
  code_ = 1;
  open_ = true;
  if (size_ < cap_) {
    ++size_;  // reserve the code byte; it is written when the block closes
  } else {
    ok_ = false;
  }
}

void CobsEncoder::close_block() {
  if (ok_) out_[code_pos_] = code_;
  open_ = false;
}

void CobsEncoder::put(std::uint8_t byte) {
  // A full block was closed without an implied zero; the next byte starts a new one.
  if (!open_) open_block();
  if (byte == 0) {
    // The zero is represented by ending the block here: the decoder re-inserts it.
    close_block();
    open_block();
    return;
  }
  if (!ok_ || size_ >= cap_) {
    ok_ = false;
    return;
  }
  out_[size_++] = byte;
  if (++code_ == 0xFF) close_block();  // 254 data bytes: the longest block
}

std::size_t CobsEncoder::finish() {
  // Canonical form: after a final full block, no empty block follows.
  if (open_) close_block();
  return ok_ ? size_ : 0;
}

std::size_t cobs_encode(const std::uint8_t* in, std::size_t len, std::uint8_t* out,
                        std::size_t out_cap) {
  CobsEncoder enc(out, out_cap);
  for (std::size_t i = 0; i < len; ++i) enc.put(in[i]);
  return enc.finish();
}

bool cobs_decode(const std::uint8_t* in, std::size_t len, std::uint8_t* out, std::size_t out_cap,
                 std::size_t* out_len) {
  if (len == 0) return false;  // the shortest encoding (of an empty input) is "01"
  std::size_t i = 0;
  std::size_t o = 0;
  std::uint8_t prev_code = 0;
  while (i < len) {
    const std::uint8_t code = in[i++];
    if (code == 0) return false;
    // "FF <254 bytes> 01" decodes like "FF <254 bytes>": reject the longer spelling.
    if (code == 1 && i == len && prev_code == 0xFF) return false;
    for (std::uint8_t k = 1; k < code; ++k) {
      if (i >= len || in[i] == 0 || o >= out_cap) return false;
      out[o++] = in[i++];
    }
    if (code != 0xFF && i < len) {
      if (o >= out_cap) return false;
      out[o++] = 0;
    }
    prev_code = code;
  }
  *out_len = o;
  return true;
}

}  // namespace virhc::proto
