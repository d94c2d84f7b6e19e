/**
 * @file crc16.hpp
 * @brief CRC-16/CCITT-FALSE, the packet checksum (poly 0x1021, init 0xFFFF, no reflection,
 * xorout 0; "123456789" -> 0x29B1).
 */
#pragma once

#include <cstddef>
#include <cstdint>

namespace virhc::proto {

/** Initial CRC register value. */
constexpr std::uint16_t kCrcInit = 0xFFFF;

/** @brief Fold one byte into a running CRC (start from kCrcInit; no final xor). */
std::uint16_t crc16_update(std::uint16_t crc, std::uint8_t byte);

/** @brief CRC of @p len bytes at @p data, continuing from @p crc. */
std::uint16_t crc16(const std::uint8_t* data, std::size_t len, std::uint16_t crc = kCrcInit);

}  // namespace virhc::proto
