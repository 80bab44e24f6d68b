#include "dtppo/fw/link.h"

#include <cstring>

#include "dtppo/fw/crc32c.h"

namespace dtppo::fw {
namespace {

void put16(uint8_t* p, uint16_t v) {
  p[0] = static_cast<uint8_t>(v);
  p[1] = static_cast<uint8_t>(v >> 8);
}
void put32(uint8_t* p, uint32_t v) {
  put16(p, static_cast<uint16_t>(v));
  put16(p + 2, static_cast<uint16_t>(v >> 16));
}
uint16_t get16(const uint8_t* p) {
  return static_cast<uint16_t>(p[0] | (p[1] << 8));
}
uint32_t get32(const uint8_t* p) {
  return get16(p) | (static_cast<uint32_t>(get16(p + 2)) << 16);
}

}  // namespace

size_t raw_frame(const Header& h, const uint8_t* payload, size_t n, uint8_t* out) {
  out[0] = h.version;
  out[1] = static_cast<uint8_t>(h.type);
  put16(out + 2, h.payload_len);
  put16(out + 4, h.session);
  put16(out + 6, 0);
  put32(out + 8, h.seq);
  if (n > 0) std::memcpy(out + kHeaderSize, payload, n);
  const size_t body = kHeaderSize + n;
  put32(out + body, crc32c(out, body));
  return body + kCrcSize;
}

size_t wire_from_raw(const uint8_t* raw, size_t n, uint8_t* out, size_t cap) {
  if (cap < 1) return 0;
  const size_t e = cobs_encode(raw, n, out, cap - 1);
  if (e == 0) return 0;
  out[e] = 0;
  return e + 1;
}

size_t LinkSender::encode(const Message& m, uint8_t* out, size_t cap) {
  uint8_t payload[kMaxPayload];
  const size_t n = encode_payload(m, payload);
  if (n == 0) return 0;
  Header h;
  h.type = m.header.type;
  h.payload_len = static_cast<uint16_t>(n);
  h.session = session_;
  h.seq = seq_;
  uint8_t raw[kMaxRawFrame];
  const size_t r = raw_frame(h, payload, n, raw);
  const size_t w = wire_from_raw(raw, r, out, cap);
  if (w != 0) ++seq_;
  return w;
}

void LinkReceiver::count_reject(Reject r) {
  if (r < Reject::kCount) ++c_.rejected[static_cast<int>(r)];
}

LinkReceiver::Event LinkReceiver::reject(Reject r) {
  last_ = r;
  count_reject(r);
  return Event::kRejected;
}

LinkReceiver::Event LinkReceiver::push(uint8_t byte) {
  if (byte != 0) {
    if (len_ < sizeof buf_) {
      buf_[len_++] = byte;
    } else {
      overflow_ = true;  // keep discarding until the delimiter
    }
    return Event::kNone;
  }
  const size_t n = len_;
  const bool over = overflow_;
  len_ = 0;
  overflow_ = false;
  if (over) return reject(Reject::kOversized);
  if (n == 0) return Event::kNone;
  return decode_frame(buf_, n);
}

LinkReceiver::Event LinkReceiver::decode_frame(const uint8_t* encoded, size_t n) {
  if (n > kMaxEncodedFrame) return reject(Reject::kOversized);
  uint8_t raw[kMaxEncodedFrame];
  const long d = cobs_decode(encoded, n, raw, sizeof raw);
  if (d < 0) return reject(Reject::kCobs);
  const size_t len = static_cast<size_t>(d);
  if (len > kMaxRawFrame) return reject(Reject::kOversized);
  if (len < kHeaderSize + kCrcSize) return reject(Reject::kTruncated);
  // The CRC first: nothing of a corrupted frame is trusted, not even its length.
  const size_t body = len - kCrcSize;
  if (crc32c(raw, body) != get32(raw + body)) return reject(Reject::kCrc);
  Header h;
  h.version = raw[0];
  h.type = static_cast<MsgType>(raw[1]);
  h.payload_len = get16(raw + 2);
  h.session = get16(raw + 4);
  h.seq = get32(raw + 8);
  if (h.version != kProtocolVersion) return reject(Reject::kVersion);
  if (get16(raw + 6) != 0) return reject(Reject::kVersion);  // reserved must be 0 in version 1
  if (h.payload_len > kMaxPayload) return reject(Reject::kOversized);
  const size_t have = body - kHeaderSize;
  if (have < h.payload_len) return reject(Reject::kTruncated);
  if (have > h.payload_len) return reject(Reject::kTrailing);
  if (payload_size(h.type) == 0) return reject(Reject::kType);
  Reject why = Reject::kCount;
  if (!decode_payload(h.type, raw + kHeaderSize, have, msg_, &why)) return reject(why);
  // Session and order, last: only a frame that is valid in every other way moves them.
  if (!have_session_ || h.session != session_) {
    have_session_ = true;
    session_ = h.session;
    ++c_.sessions;
  } else {
    const uint32_t diff = h.seq - last_seq_;
    if (diff == 0) return reject(Reject::kDuplicate);
    if (static_cast<int32_t>(diff) < 0) return reject(Reject::kOutOfOrder);
    c_.lost += diff - 1;
  }
  last_seq_ = h.seq;
  msg_.header = h;
  ++c_.ok;
  return Event::kMessage;
}

}  // namespace dtppo::fw
