#include "dtppo/fw/crc32c.h"

namespace dtppo::fw {
namespace {

struct Table {
  uint32_t v[256];
};

constexpr Table make_table() {
  Table t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0x82F63B78u : (c >> 1);
    t.v[i] = c;
  }
  return t;
}

constexpr Table kTable = make_table();

}  // namespace

uint32_t crc32c_update(uint32_t crc, const uint8_t* data, size_t n) {
  for (size_t i = 0; i < n; ++i) crc = kTable.v[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return crc;
}

}  // namespace dtppo::fw
