/**
 * @file fmt.hpp
 * @brief Minimal text formatting into a caller's buffer (printf would pull in malloc).
 */
#pragma once

#include <cstddef>
#include <cstdint>

namespace virhc::board::fmt {

/** @brief Append-only text buffer of fixed capacity; silently truncates. */
class Line {
 public:
  Line(char* buf, std::size_t cap) : buf_(buf), cap_(cap) {}

  /** @brief Append a NUL-terminated string. */
  Line& str(const char* s) {
    while (*s != '\0') put(*s++);
    return *this;
  }
  /** @brief Append @p v in decimal. */
  Line& dec(std::uint64_t v) {
    char tmp[20];
    std::size_t n = 0;
    do {
      tmp[n++] = static_cast<char>('0' + v % 10);
      v /= 10;
    } while (v != 0);
    while (n > 0) put(tmp[--n]);
    return *this;
  }
  /** @brief Append @p v as "0x" and @p digits hex digits (leading zeros kept). */
  Line& hex(std::uint64_t v, unsigned digits = 8) {
    str("0x");
    for (unsigned i = digits; i-- > 0;) put("0123456789abcdef"[(v >> (4 * i)) & 0xF]);
    return *this;
  }
  /** @brief Append one character. */
  Line& put(char c) {
    if (len_ < cap_) buf_[len_++] = c;
    return *this;
  }
  /** @brief The bytes written so far. */
  const std::uint8_t* data() const { return reinterpret_cast<const std::uint8_t*>(buf_); }
  /** @brief Number of bytes written so far. */
  std::size_t size() const { return len_; }

 private:
  char* buf_;
  std::size_t cap_;
  std::size_t len_ = 0;
};

}  // namespace virhc::board::fmt
