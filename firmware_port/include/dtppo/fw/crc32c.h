// CRC-32C (Castagnoli), the frame check of the link protocol (PROTOCOL.md).
// Polynomial 0x1EDC6F41 (reflected 0x82F63B78), init 0xFFFFFFFF, reflected in
// and out, xorout 0xFFFFFFFF; check value crc32c("123456789") = 0xE3069283.
// Freestanding: a 1 KiB constexpr table in flash, no state.
#pragma once

#include <cstddef>
#include <cstdint>

namespace dtppo::fw {

constexpr uint32_t kCrc32cCheck = 0xE3069283u;

// CRC of `n` bytes starting from a running value (start with crc32c_init(),
// finish with crc32c_final()); crc32c() does all three.
constexpr uint32_t crc32c_init() {
  return 0xFFFFFFFFu;
}
uint32_t crc32c_update(uint32_t crc, const uint8_t* data, size_t n);
constexpr uint32_t crc32c_final(uint32_t crc) {
  return crc ^ 0xFFFFFFFFu;
}
inline uint32_t crc32c(const uint8_t* data, size_t n) {
  return crc32c_final(crc32c_update(crc32c_init(), data, n));
}

}  // namespace dtppo::fw
