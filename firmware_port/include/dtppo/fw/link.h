// Link layer: frames <-> byte stream (COBS + 0x00, CRC-32C, header checks,
// session and sequence numbers). Freestanding: fixed buffers, no heap.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dtppo/fw/cobs.h"
#include "dtppo/fw/protocol.h"

namespace dtppo::fw {

// Largest COBS-encoded frame on the wire, without and with the delimiter.
constexpr size_t kMaxEncodedFrame = cobs_max_encoded(kMaxRawFrame);
constexpr size_t kMaxWireFrame = kMaxEncodedFrame + 1;

// Writes header | payload | CRC-32C into `out` (>= kHeaderSize + n + kCrcSize).
// The header is written as given (payload_len is NOT recomputed, so tests can
// lie). Returns the raw frame length.
size_t raw_frame(const Header& h, const uint8_t* payload, size_t n, uint8_t* out);

// COBS-encodes a raw frame and appends the 0x00 delimiter. Returns the wire
// length, 0 when `cap` is too small.
size_t wire_from_raw(const uint8_t* raw, size_t n, uint8_t* out, size_t cap);

// Sends messages: fills in version, session, seq and payload_len.
class LinkSender {
 public:
  explicit LinkSender(uint16_t session = 1) : session_(session) {}
  // Encodes `m` (type from m.header.type) into `out`. Returns the wire length
  // (delimiter included), 0 when `cap` is too small or the type is unknown.
  size_t encode(const Message& m, uint8_t* out, size_t cap);
  uint32_t next_seq() const { return seq_; }
  uint16_t session() const { return session_; }

 private:
  uint16_t session_;
  uint32_t seq_ = 0;
};

// Receives messages from a byte stream, one byte at a time. Every frame is
// either accepted (Event::kMessage, message() holds it) or rejected and
// counted (Event::kRejected, last_reject() says why). Empty frames (two 0x00 in
// a row, used to resynchronise) are ignored and not counted.
class LinkReceiver {
 public:
  enum class Event : uint8_t { kNone, kMessage, kRejected };

  Event push(uint8_t byte);
  // Checks one complete COBS-encoded frame (no delimiter); push() calls it.
  Event decode_frame(const uint8_t* encoded, size_t n);

  const Message& message() const { return msg_; }
  Reject last_reject() const { return last_; }
  const LinkCounters& counters() const { return c_; }
  // Counts a rejection decided above the link layer (kStale, kUnexpected).
  void count_reject(Reject r);
  // Forgets the session: the next valid frame starts a new one.
  void forget_session() { have_session_ = false; }

 private:
  Event reject(Reject r);

  uint8_t buf_[kMaxEncodedFrame] = {};
  size_t len_ = 0;
  bool overflow_ = false;
  bool have_session_ = false;
  uint16_t session_ = 0;
  uint32_t last_seq_ = 0;
  Message msg_;
  Reject last_ = Reject::kCount;
  LinkCounters c_;
};

}  // namespace dtppo::fw
