#include "crc16.hpp"

namespace virhc::proto {

// Bitwise rather than a 256-entry table: at most kMaxPacket (1 KiB) per frame at a few
// hundred frames per second costs microseconds, and it keeps the table's 512 bytes out of
// flash.
std::uint16_t crc16_update(std::uint16_t crc, std::uint8_t byte) {
  // Work in unsigned int so no shift ever happens on a (promoted) signed value.
  unsigned int c = static_cast<unsigned int>(crc) ^ (static_cast<unsigned int>(byte) << 8);
  for (int bit = 0; bit < 8; ++bit) {
    c = (c & 0x8000u) ? ((c << 1) ^ 0x1021u) : (c << 1);
  }
  return static_cast<std::uint16_t>(c & 0xFFFFu);
}

std::uint16_t crc16(const std::uint8_t* data, std::size_t len, std::uint16_t crc) {
  for (std::size_t i = 0; i < len; ++i) crc = crc16_update(crc, data[i]);
  return crc;
}

}  // namespace virhc::proto
