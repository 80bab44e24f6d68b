// Link protocol: CRC-32C, COBS, payload codec, and every rejection case of the
// receiver (PROTOCOL.md): corrupted, truncated, oversized, trailing, bad
// version/type/size/value, duplicated and out-of-order frames.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "dtppo/fw/cobs.h"
#include "dtppo/fw/crc32c.h"
#include "dtppo/fw/link.h"

using namespace dtppo::fw;

namespace {

using Bytes = std::vector<uint8_t>;

Message sensor_msg(uint32_t tick) {
  Message m;
  m.header.type = MsgType::kSensor;
  m.sensor = SensorFrame{};
  m.sensor.tick = tick;
  m.sensor.n_neighbors = 2;
  for (int i = 0; i < kObsDim; ++i) m.sensor.obs[i] = 0.25f * static_cast<float>(i - 40);
  m.sensor.last_reward = -1.5f;
  m.sensor.prev_action[3] = 0.75f;
  return m;
}

Bytes wire(LinkSender& tx, const Message& m) {
  Bytes w(kMaxWireFrame);
  w.resize(tx.encode(m, w.data(), w.size()));
  return w;
}

// Raw frame with the header as given (CRC computed), COBS-framed.
Bytes crafted(const Header& h, const Bytes& payload) {
  Bytes raw(kHeaderSize + payload.size() + kCrcSize);
  raw.resize(raw_frame(h, payload.data(), payload.size(), raw.data()));
  Bytes w(cobs_max_encoded(raw.size()) + 1);
  w.resize(wire_from_raw(raw.data(), raw.size(), w.data(), w.size()));
  return w;
}

Bytes payload_of(const Message& m) {
  Bytes p(kMaxPayload);
  p.resize(encode_payload(m, p.data()));
  return p;
}

struct Fed {
  int messages = 0;
  int rejected = 0;
  Reject last = Reject::kCount;
};

Fed feed(LinkReceiver& rx, const Bytes& b) {
  Fed f;
  for (uint8_t c : b) {
    const auto ev = rx.push(c);
    if (ev == LinkReceiver::Event::kMessage) ++f.messages;
    if (ev == LinkReceiver::Event::kRejected) {
      ++f.rejected;
      f.last = rx.last_reject();
    }
  }
  return f;
}

uint32_t count(const LinkReceiver& rx, Reject r) {
  return rx.counters().rejected[static_cast<int>(r)];
}

// Expects `b` to be rejected exactly once, for `why`, with nothing accepted.
void expect_rejected(LinkReceiver& rx, const Bytes& b, Reject why) {
  const uint32_t ok_before = rx.counters().ok;
  const uint32_t n_before = count(rx, why);
  const Fed f = feed(rx, b);
  EXPECT_EQ(f.messages, 0);
  EXPECT_EQ(f.rejected, 1);
  EXPECT_EQ(f.last, why) << reject_name(f.last);
  EXPECT_EQ(count(rx, why), n_before + 1);
  EXPECT_EQ(rx.counters().ok, ok_before);
}

}  // namespace

TEST(Crc32c, CheckValueAndIncremental) {
  const char* s = "123456789";
  const auto* p = reinterpret_cast<const uint8_t*>(s);
  EXPECT_EQ(crc32c(p, 9), kCrc32cCheck);
  EXPECT_EQ(crc32c_final(crc32c_update(crc32c_update(crc32c_init(), p, 4), p + 4, 5)), kCrc32cCheck);
  EXPECT_EQ(crc32c(p, 0), 0u);
}

TEST(Cobs, KnownVectors) {
  // From the COBS paper / Wikipedia examples.
  struct V {
    Bytes in, out;
  } vs[] = {
      {{0x00}, {0x01, 0x01}},
      {{0x00, 0x00}, {0x01, 0x01, 0x01}},
      {{0x11, 0x22, 0x00, 0x33}, {0x03, 0x11, 0x22, 0x02, 0x33}},
      {{0x11, 0x22, 0x33, 0x44}, {0x05, 0x11, 0x22, 0x33, 0x44}},
      {{0x11, 0x00, 0x00, 0x00}, {0x02, 0x11, 0x01, 0x01, 0x01}},
  };
  for (const V& v : vs) {
    Bytes e(cobs_max_encoded(v.in.size()));
    e.resize(cobs_encode(v.in.data(), v.in.size(), e.data(), e.size()));
    EXPECT_EQ(e, v.out);
    Bytes d(v.in.size());
    ASSERT_EQ(cobs_decode(e.data(), e.size(), d.data(), d.size()), static_cast<long>(v.in.size()));
    EXPECT_EQ(d, v.in);
  }
}

TEST(Cobs, RoundTripLongRunsAndInPlace) {
  for (size_t n : {0u, 1u, 253u, 254u, 255u, 508u, 600u}) {
    for (int zeros : {0, 1}) {
      Bytes in(n);
      for (size_t i = 0; i < n; ++i) in[i] = zeros && i % 97 == 5 ? 0 : static_cast<uint8_t>(1 + i % 255);
      Bytes e(cobs_max_encoded(n));
      const size_t k = cobs_encode(in.data(), n, e.data(), e.size());
      ASSERT_GT(k, 0u);
      e.resize(k);
      for (uint8_t c : e) EXPECT_NE(c, 0);
      ASSERT_EQ(cobs_decode(e.data(), k, e.data(), e.size()), static_cast<long>(n));  // in place
      e.resize(n);
      EXPECT_EQ(e, in);
    }
  }
}

TEST(Cobs, RejectsBadInput) {
  uint8_t out[16];
  const uint8_t zero[] = {0x02, 0x00};
  EXPECT_EQ(cobs_decode(zero, 2, out, sizeof out), -1);
  const uint8_t past_end[] = {0x05, 0x11};
  EXPECT_EQ(cobs_decode(past_end, 2, out, sizeof out), -1);
  const uint8_t too_long[] = {0x04, 0x11, 0x22, 0x33};
  EXPECT_EQ(cobs_decode(too_long, 4, out, 2), -1);
  uint8_t small[4];
  EXPECT_EQ(cobs_encode(out, 8, small, sizeof small), 0u);
}

TEST(Codec, EveryTypeRoundTrips) {
  LinkSender tx(7);
  LinkReceiver rx;
  Message ms[6];
  ms[0] = sensor_msg(3);
  ms[1].header.type = MsgType::kNeighbor;
  ms[1].neighbor = NeighborFrame{};
  ms[1].neighbor.tick = 3;
  ms[1].neighbor.slot = 3;
  ms[1].neighbor.exists = 1;
  ms[1].neighbor.rel_pos[2] = -2.0f;
  ms[1].neighbor.prev_reward = 0.5f;
  ms[2].header.type = MsgType::kSetpoint;
  ms[2].setpoint = SetpointFrame{};
  ms[2].setpoint.tick = 9;
  ms[2].setpoint.status = SetpointStatus::kHold;
  ms[2].setpoint.action[1] = -0.125f;
  ms[2].setpoint.step_cycles = 123456;
  ms[3].header.type = MsgType::kHeartbeat;
  ms[3].heartbeat = Heartbeat{};
  ms[3].heartbeat.time_us = 0x123456789ull;
  ms[3].heartbeat.cycles_hz = 25000000;
  ms[4].header.type = MsgType::kStatus;
  ms[4].status = StatusFrame{};
  ms[4].status.link.rejected[static_cast<int>(Reject::kCrc)] = 5;
  ms[4].status.app.worst_step_cycles = 77;
  ms[5].header.type = MsgType::kCommand;
  ms[5].command = CommandFrame{};
  ms[5].command.command = Command::kShutdown;
  for (const Message& m : ms) {
    const Bytes w = wire(tx, m);
    ASSERT_FALSE(w.empty());
    EXPECT_EQ(w.back(), 0);
    EXPECT_LE(w.size(), kMaxWireFrame);
    const Fed f = feed(rx, w);
    ASSERT_EQ(f.messages, 1) << static_cast<int>(m.header.type);
    const Message& got = rx.message();
    EXPECT_EQ(got.header.type, m.header.type);
    EXPECT_EQ(got.header.session, 7);
    EXPECT_EQ(payload_of(got), payload_of(m));
  }
  EXPECT_EQ(rx.message().command.command, Command::kShutdown);
  EXPECT_EQ(rx.counters().ok, 6u);
  EXPECT_EQ(rx.counters().sessions, 1u);
  EXPECT_EQ(rx.counters().lost, 0u);
  EXPECT_EQ(payload_size(MsgType::kSensor), 392u);
  EXPECT_EQ(payload_size(MsgType::kNeighbor), 420u);
}

TEST(Codec, FieldOrderIsLittleEndian) {
  Message m = sensor_msg(0x04030201u);
  const Bytes p = payload_of(m);
  EXPECT_EQ(p[0], 1);
  EXPECT_EQ(p[3], 4);
  EXPECT_EQ(p[4], 1);  // layout_version 1, u16 LE
  EXPECT_EQ(p[5], 0);
  EXPECT_EQ(p[6], 2);  // n_neighbors
  float f;
  std::memcpy(&f, &p[8], 4);
  EXPECT_EQ(f, -10.0f);  // obs[0]
}

class Reject_ : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(feed(rx, wire(tx, sensor_msg(1))).messages, 1); }
  Header next(MsgType t, size_t len) {
    Header h;
    h.type = t;
    h.session = tx.session();
    h.seq = tx.next_seq();
    h.payload_len = static_cast<uint16_t>(len);
    return h;
  }
  LinkSender tx{3};
  LinkReceiver rx;
};

TEST_F(Reject_, Corrupted) {
  // Every single-bit error in a frame is rejected (CRC, or COBS when it hits a code byte).
  const Message m = sensor_msg(2);
  const Bytes p = payload_of(m);
  Bytes raw(kMaxRawFrame);
  raw.resize(raw_frame(next(MsgType::kSensor, p.size()), p.data(), p.size(), raw.data()));
  for (size_t i = 0; i < raw.size(); i += 7) {
    Bytes bad = raw;
    bad[i] ^= static_cast<uint8_t>(1u << (i % 8));
    Bytes w(kMaxWireFrame);
    w.resize(wire_from_raw(bad.data(), bad.size(), w.data(), w.size()));
    expect_rejected(rx, w, Reject::kCrc);
  }
  // Bit errors on the wire (after COBS) are rejected too, never accepted.
  const Bytes good = wire(tx, m);
  for (size_t i = 0; i + 1 < good.size(); i += 5) {
    Bytes bad = good;
    bad[i] ^= 0x40;
    if (bad[i] == 0) continue;  // would split the frame; covered by the truncation tests
    const Fed f = feed(rx, bad);
    EXPECT_EQ(f.messages, 0);
    EXPECT_EQ(f.rejected, 1);
    EXPECT_TRUE(f.last == Reject::kCrc || f.last == Reject::kCobs) << reject_name(f.last);
  }
  EXPECT_EQ(rx.counters().ok, 1u);
  // Still in sync: the very frame, intact, is accepted.
  EXPECT_EQ(feed(rx, good).messages, 1);
}

TEST_F(Reject_, Truncated) {
  const Message m = sensor_msg(2);
  const Bytes p = payload_of(m);
  // Shorter than header + CRC.
  Bytes raw(kMaxRawFrame);
  raw_frame(next(MsgType::kSensor, p.size()), p.data(), p.size(), raw.data());
  Bytes w(64);
  w.resize(wire_from_raw(raw.data(), 12, w.data(), w.size()));
  expect_rejected(rx, w, Reject::kTruncated);
  // A valid CRC over a payload shorter than payload_len.
  expect_rejected(rx, crafted(next(MsgType::kSensor, p.size()), Bytes(p.begin(), p.end() - 20)),
                  Reject::kTruncated);
  // A frame cut on the wire, then the delimiter: the CRC cannot match.
  Bytes cut = wire(tx, m);
  cut.resize(cut.size() / 2);
  cut.push_back(0);
  const Fed f = feed(rx, cut);
  EXPECT_EQ(f.messages, 0);
  EXPECT_EQ(f.rejected, 1);
}

TEST_F(Reject_, Oversized) {
  Bytes junk(kMaxEncodedFrame + 10, 0x42);
  junk.push_back(0);
  expect_rejected(rx, junk, Reject::kOversized);
  // A header claiming more than kMaxPayload.
  const Bytes p = payload_of(sensor_msg(2));
  expect_rejected(rx, crafted(next(MsgType::kSensor, kMaxPayload + 1), p), Reject::kOversized);
  // The receiver resynchronises after an overflow.
  EXPECT_EQ(feed(rx, wire(tx, sensor_msg(3))).messages, 1);
}

TEST_F(Reject_, TrailingBytes) {
  Bytes p = payload_of(sensor_msg(2));
  const size_t n = p.size();
  p.push_back(0xAA);
  expect_rejected(rx, crafted(next(MsgType::kSensor, n), p), Reject::kTrailing);
}

TEST_F(Reject_, VersionTypeSize) {
  const Bytes p = payload_of(sensor_msg(2));
  Header h = next(MsgType::kSensor, p.size());
  h.version = 2;
  expect_rejected(rx, crafted(h, p), Reject::kVersion);
  expect_rejected(rx, crafted(next(static_cast<MsgType>(0x42), p.size()), p), Reject::kType);
  expect_rejected(rx, crafted(next(MsgType::kHeartbeat, p.size()), p), Reject::kPayloadSize);
}

TEST_F(Reject_, BadValues) {
  Message m = sensor_msg(2);
  m.sensor.obs[90] = std::nanf("");
  expect_rejected(rx, crafted(next(MsgType::kSensor, 392), payload_of(m)), Reject::kBadValue);
  m = sensor_msg(2);
  m.sensor.last_reward = INFINITY;
  expect_rejected(rx, crafted(next(MsgType::kSensor, 392), payload_of(m)), Reject::kBadValue);
  m = sensor_msg(2);
  m.sensor.n_neighbors = 5;
  expect_rejected(rx, crafted(next(MsgType::kSensor, 392), payload_of(m)), Reject::kBadValue);
  m = sensor_msg(2);
  m.sensor.layout_version = 2;
  expect_rejected(rx, crafted(next(MsgType::kSensor, 392), payload_of(m)), Reject::kBadValue);
  Message n;
  n.header.type = MsgType::kNeighbor;
  n.neighbor = NeighborFrame{};
  n.neighbor.slot = 4;
  expect_rejected(rx, crafted(next(MsgType::kNeighbor, 420), payload_of(n)), Reject::kBadValue);
  Message c;
  c.header.type = MsgType::kCommand;
  c.command = CommandFrame{};
  c.command.command = static_cast<Command>(9);
  expect_rejected(rx, crafted(next(MsgType::kCommand, 8), payload_of(c)), Reject::kBadValue);
}

TEST_F(Reject_, DuplicatedAndOutOfOrder) {
  const Bytes a = wire(tx, sensor_msg(2));
  const Bytes b = wire(tx, sensor_msg(3));
  ASSERT_EQ(feed(rx, a).messages, 1);
  expect_rejected(rx, a, Reject::kDuplicate);
  ASSERT_EQ(feed(rx, b).messages, 1);
  expect_rejected(rx, a, Reject::kOutOfOrder);
  expect_rejected(rx, b, Reject::kDuplicate);
  EXPECT_EQ(rx.counters().lost, 0u);
}

TEST_F(Reject_, GapsAreCountedAsLostAndSessionsRestart) {
  const Bytes skipped = wire(tx, sensor_msg(2));
  (void)skipped;
  wire(tx, sensor_msg(3));
  ASSERT_EQ(feed(rx, wire(tx, sensor_msg(4))).messages, 1);
  EXPECT_EQ(rx.counters().lost, 2u);
  // A restarted peer (new session) starts again at seq 0: accepted.
  LinkSender again(4);
  ASSERT_EQ(feed(rx, wire(again, sensor_msg(1))).messages, 1);
  EXPECT_EQ(rx.counters().sessions, 2u);
  // Sequence numbers wrap around (serial-number arithmetic).
  LinkReceiver rx2;
  Header h = next(MsgType::kSensor, 392);
  h.seq = 0xFFFFFFFFu;
  ASSERT_EQ(feed(rx2, crafted(h, payload_of(sensor_msg(1)))).messages, 1);
  h.seq = 0;
  ASSERT_EQ(feed(rx2, crafted(h, payload_of(sensor_msg(2)))).messages, 1);
  EXPECT_EQ(rx2.counters().lost, 0u);
}

TEST_F(Reject_, EmptyFramesAndResyncAreFree) {
  EXPECT_EQ(feed(rx, Bytes{0, 0, 0}).rejected, 0);
  // Garbage before a frame costs one rejection, then the next frame is fine.
  Bytes g = {0x07, 0x01, 0x02, 0};
  const Bytes w = wire(tx, sensor_msg(5));
  g.insert(g.end(), w.begin(), w.end());
  const Fed f = feed(rx, g);
  EXPECT_EQ(f.rejected, 1);
  EXPECT_EQ(f.last, Reject::kCobs);
  EXPECT_EQ(f.messages, 1);
}
