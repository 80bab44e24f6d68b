// COBS (Consistent Overhead Byte Stuffing, Cheshire & Baker 1999): the framing
// of the link protocol. An encoded frame holds no 0x00 byte; 0x00 delimits
// frames on the byte stream. Overhead: at most 1 byte per 254, plus 1.
#pragma once

#include <cstddef>
#include <cstdint>

namespace dtppo::fw {

// Worst-case encoded size of n raw bytes (without the 0x00 delimiter).
constexpr size_t cobs_max_encoded(size_t n) {
  return n + n / 254 + 1;
}

// Encodes `n` bytes of `in` into `out` (capacity `cap`, must not overlap `in`).
// Returns the encoded length, or 0 when `cap` is too small. No delimiter is written.
size_t cobs_encode(const uint8_t* in, size_t n, uint8_t* out, size_t cap);

// Decodes `n` encoded bytes (no delimiter) into `out` (capacity `cap`; may be
// the same buffer as `in`: decoding never writes ahead of reading). Returns the
// decoded length, or -1 when the input is not valid COBS (a 0x00 byte, or a code
// byte pointing past the end) or `out` is too small.
long cobs_decode(const uint8_t* in, size_t n, uint8_t* out, size_t cap);

}  // namespace dtppo::fw
