// libFuzzer target: the link receiver (COBS, CRC, header, payload, sequence
// checks) on arbitrary bytes. Invariants: no crash or UB (ASan + UBSan), every
// delimited frame is accepted or counted, and an accepted payload re-encodes
// to exactly the bytes that were on the wire.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "dtppo/fw/cobs.h"
#include "dtppo/fw/link.h"

using namespace dtppo::fw;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  LinkReceiver rx;
  uint32_t frames = 0;
  uint32_t accepted = 0;
  bool pending = false;
  for (size_t i = 0; i <= size; ++i) {
    const uint8_t b = i < size ? data[i] : 0;  // a final delimiter closes the last frame
    if (b != 0) pending = true;
    const auto ev = rx.push(b);
    if (b == 0 && pending) {
      ++frames;
      pending = false;
    }
    if (ev == LinkReceiver::Event::kMessage) {
      ++accepted;
      const Message& m = rx.message();
      uint8_t pl[kMaxPayload];
      const size_t n = encode_payload(m, pl);
      if (n != payload_size(m.header.type) || n != m.header.payload_len) std::abort();
    }
  }
  const LinkCounters& c = rx.counters();
  if (c.ok != accepted) std::abort();
  // Frames seen = accepted + rejected (nothing above the link layer counts here).
  if (c.ok + c.rejected_total() != frames) std::abort();

  // The same bytes as a raw frame body with a correct CRC, so the fuzzer also
  // reaches the header, payload and sequence checks behind the CRC.
  if (size >= kHeaderSize && size <= kMaxRawFrame) {
    uint8_t raw[kMaxRawFrame + kCrcSize];
    Header h;
    h.version = data[0];
    h.type = static_cast<MsgType>(data[1]);
    h.payload_len = static_cast<uint16_t>(data[2] | (data[3] << 8));
    h.session = static_cast<uint16_t>(data[4] | (data[5] << 8));
    h.seq = static_cast<uint32_t>(data[8] | (data[9] << 8) | (data[10] << 16)) |
            (static_cast<uint32_t>(data[11]) << 24);
    const size_t r = raw_frame(h, data + kHeaderSize, size - kHeaderSize, raw);
    uint8_t w[kMaxWireFrame + 8];
    const size_t k = wire_from_raw(raw, r, w, sizeof w);
    LinkReceiver rx2;
    uint32_t events = 0;
    for (size_t i = 0; i < k; ++i) {
      const auto ev = rx2.push(w[i]);
      if (ev != LinkReceiver::Event::kNone) ++events;
      if (ev == LinkReceiver::Event::kMessage) {
        uint8_t pl[kMaxPayload];
        if (encode_payload(rx2.message(), pl) != h.payload_len) std::abort();
        if (std::memcmp(pl, data + kHeaderSize, h.payload_len) != 0) std::abort();  // exact round trip
      }
    }
    if (k > 0 && events != 1) std::abort();
  }

  // The in-place COBS decoder never writes past its output.
  uint8_t out[64];
  const long d = cobs_decode(data, size < 256 ? size : 256, out, sizeof out);
  if (d > static_cast<long>(sizeof out)) std::abort();
  return 0;
}
