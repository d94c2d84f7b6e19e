/**
 * @file wire.hpp
 * @brief Little-endian writer and reader over a caller-owned byte buffer, with bounds.
 *
 * Every multi-byte field is assembled byte by byte, so the code is independent of the
 * host's endianness and alignment (the Cortex-M7 faults on some unaligned accesses).
 * Doubles go through std::memcpy into a uint64_t: the only type pun the standard allows.
 * Neither class ever writes or reads outside [buf, buf + cap): an overrun sets ok()
 * to false and the offending access is dropped, so a codec bug cannot corrupt memory.
 */
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace virhc::proto {

/** Appends little-endian fields to a buffer of fixed capacity. */
class Writer {
 public:
  /** @brief Start writing at @p buf, which holds @p cap bytes. */
  Writer(std::uint8_t* buf, std::size_t cap) : buf_(buf), cap_(cap) {}

  /** @brief Append one byte. */
  void u8(std::uint8_t v) {
    if (size_ >= cap_) {
      ok_ = false;
      return;
    }
    buf_[size_++] = v;
  }
  /** @brief Append a 16-bit unsigned integer, least significant byte first. */
  void u16(std::uint16_t v) { uint_le(v, 2); }
  /** @brief Append a 32-bit unsigned integer, least significant byte first. */
  void u32(std::uint32_t v) { uint_le(v, 4); }
  /** @brief Append a 64-bit unsigned integer, least significant byte first. */
  void u64(std::uint64_t v) { uint_le(v, 8); }
  /** @brief Append an IEEE-754 binary64 as its bit pattern, little-endian (NaN payloads kept). */
  void f64(double v) {
    std::uint64_t bits;
    static_assert(sizeof bits == sizeof v, "double must be binary64");
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  /** @brief Append @p n doubles. */
  void f64s(const double* v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) f64(v[i]);
  }
  /** @brief Append @p n raw bytes. */
  void bytes(const std::uint8_t* v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) u8(v[i]);
  }
  /**
   * @brief Append a char[n] field: the C string @p s up to its NUL (at most n bytes),
   * then NUL padding up to n.
   */
  void chars(const char* s, std::size_t n) {
    std::size_t i = 0;
    for (; i < n && s[i] != '\0'; ++i) u8(static_cast<std::uint8_t>(s[i]));
    for (; i < n; ++i) u8(0);
  }

  /** @brief Bytes written so far. */
  std::size_t size() const { return size_; }
  /** @brief False once any append did not fit. */
  bool ok() const { return ok_; }

 private:
  void uint_le(std::uint64_t v, int nbytes) {
    for (int i = 0; i < nbytes; ++i) u8(static_cast<std::uint8_t>(v >> (8 * i)));
  }

  std::uint8_t* buf_;
  std::size_t cap_;
  std::size_t size_ = 0;
  bool ok_ = true;
};

/** Consumes little-endian fields from a buffer of known length. */
class Reader {
 public:
  /** @brief Start reading @p len bytes at @p buf. */
  Reader(const std::uint8_t* buf, std::size_t len) : buf_(buf), len_(len) {}

  /** @brief Next byte, or 0 (and ok() false) past the end. */
  std::uint8_t u8() {
    if (pos_ >= len_) {
      ok_ = false;
      return 0;
    }
    return buf_[pos_++];
  }
  /** @brief Next little-endian 16-bit unsigned integer. */
  std::uint16_t u16() { return static_cast<std::uint16_t>(uint_le(2)); }
  /** @brief Next little-endian 32-bit unsigned integer. */
  std::uint32_t u32() { return static_cast<std::uint32_t>(uint_le(4)); }
  /** @brief Next little-endian 64-bit unsigned integer. */
  std::uint64_t u64() { return uint_le(8); }
  /** @brief Next binary64, bit pattern preserved. */
  double f64() {
    const std::uint64_t bits = u64();
    double v;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  /** @brief Next @p n doubles into @p v. */
  void f64s(double* v, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) v[i] = f64();
  }
  /**
   * @brief Next char[n] field into @p s, which holds n + 1 chars: bytes up to the first
   * NUL are kept, the rest of @p s is zero, so @p s is always NUL-terminated.
   */
  void chars(char* s, std::size_t n) {
    bool ended = false;
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint8_t b = u8();
      if (b == 0) ended = true;
      s[i] = ended ? '\0' : static_cast<char>(b);
    }
    s[n] = '\0';
  }

  /** @brief Bytes not yet consumed. */
  std::size_t remaining() const { return len_ - pos_; }
  /** @brief False once any read ran past the end. */
  bool ok() const { return ok_; }

 private:
  std::uint64_t uint_le(int nbytes) {
    std::uint64_t v = 0;
    for (int i = 0; i < nbytes; ++i) v |= static_cast<std::uint64_t>(u8()) << (8 * i);
    return v;
  }

  const std::uint8_t* buf_;
  std::size_t len_;
  std::size_t pos_ = 0;
  bool ok_ = true;
};

/**
 * @brief Copy the C string @p src (nullptr = empty) into the char[cap + 1] field @p dst:
 * at most @p cap chars, the rest zero, so @p dst is always NUL-terminated.
 */
inline void copy_text(char* dst, std::size_t cap, const char* src) {
  std::size_t n = 0;
  while (src && n < cap && src[n] != '\0') ++n;
  std::memset(dst, 0, cap + 1);
  if (n > 0) std::memcpy(dst, src, n);
}

}  // namespace virhc::proto
