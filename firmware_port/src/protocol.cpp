#include "dtppo/fw/protocol.h"

#include <cstring>

namespace dtppo::fw {
namespace {

constexpr size_t kSensorSize = 8 + 4 * (kObsDim + 1 + kActDim);
constexpr size_t kNeighborSize = 12 + 4 * (kObsDim + 3 + 3 + kActDim + 1);
constexpr size_t kSetpointSize = 8 + 4 * kActDim + 8;
constexpr size_t kHeartbeatSize = 16;
constexpr size_t kLinkCounterWords = 1 + static_cast<size_t>(Reject::kCount) + 2;
constexpr size_t kAppCounterWords = sizeof(AppCounters) / 4;
constexpr size_t kStatusSize = 8 + 4 * (kLinkCounterWords + kAppCounterWords);
constexpr size_t kCommandSize = 8;
static_assert(sizeof(AppCounters) == 4 * kAppCounterWords, "AppCounters is u32 only");
static_assert(kSensorSize <= kMaxPayload && kNeighborSize <= kMaxPayload && kStatusSize <= kMaxPayload,
              "payloads fit kMaxPayload");

// Little-endian writer/reader over a byte buffer (sizes are checked by the callers).
struct W {
  uint8_t* p;
  size_t n = 0;
  void u8(uint8_t v) { p[n++] = v; }
  void u16(uint16_t v) {
    u8(static_cast<uint8_t>(v));
    u8(static_cast<uint8_t>(v >> 8));
  }
  void u32(uint32_t v) {
    u16(static_cast<uint16_t>(v));
    u16(static_cast<uint16_t>(v >> 16));
  }
  void u64(uint64_t v) {
    u32(static_cast<uint32_t>(v));
    u32(static_cast<uint32_t>(v >> 32));
  }
  void f32(float v) {
    uint32_t b;
    std::memcpy(&b, &v, 4);
    u32(b);
  }
  void f32s(const float* v, int k) {
    for (int i = 0; i < k; ++i) f32(v[i]);
  }
};

struct R {
  const uint8_t* p;
  size_t n = 0;
  bool finite = true;  // false once a NaN or Inf was read
  uint8_t u8() { return p[n++]; }
  uint16_t u16() {
    const uint16_t lo = u8();
    return static_cast<uint16_t>(lo | (static_cast<uint16_t>(u8()) << 8));
  }
  uint32_t u32() {
    const uint32_t lo = u16();
    return lo | (static_cast<uint32_t>(u16()) << 16);
  }
  uint64_t u64() {
    const uint64_t lo = u32();
    return lo | (static_cast<uint64_t>(u32()) << 32);
  }
  float f32() {
    const uint32_t b = u32();
    if ((b & 0x7F800000u) == 0x7F800000u) finite = false;
    float v;
    std::memcpy(&v, &b, 4);
    return v;
  }
  void f32s(float* v, int k) {
    for (int i = 0; i < k; ++i) v[i] = f32();
  }
};

void put_link(W& w, const LinkCounters& c) {
  w.u32(c.ok);
  for (uint32_t v : c.rejected) w.u32(v);
  w.u32(c.lost);
  w.u32(c.sessions);
}

void get_link(R& r, LinkCounters& c) {
  c.ok = r.u32();
  for (uint32_t& v : c.rejected) v = r.u32();
  c.lost = r.u32();
  c.sessions = r.u32();
}

void put_app(W& w, const AppCounters& c) {
  uint32_t words[kAppCounterWords];
  std::memcpy(words, &c, sizeof words);
  for (uint32_t v : words) w.u32(v);
}

void get_app(R& r, AppCounters& c) {
  uint32_t words[kAppCounterWords];
  for (uint32_t& v : words) v = r.u32();
  std::memcpy(&c, words, sizeof words);
}

}  // namespace

const char* reject_name(Reject r) {
  switch (r) {
    case Reject::kCobs: return "cobs";
    case Reject::kTruncated: return "truncated";
    case Reject::kOversized: return "oversized";
    case Reject::kTrailing: return "trailing";
    case Reject::kCrc: return "crc";
    case Reject::kVersion: return "version";
    case Reject::kType: return "type";
    case Reject::kPayloadSize: return "payload_size";
    case Reject::kBadValue: return "bad_value";
    case Reject::kDuplicate: return "duplicate";
    case Reject::kOutOfOrder: return "out_of_order";
    case Reject::kStale: return "stale";
    case Reject::kUnexpected: return "unexpected";
    case Reject::kCount: break;
  }
  return "?";
}

size_t payload_size(MsgType t) {
  switch (t) {
    case MsgType::kSensor: return kSensorSize;
    case MsgType::kNeighbor: return kNeighborSize;
    case MsgType::kSetpoint: return kSetpointSize;
    case MsgType::kHeartbeat: return kHeartbeatSize;
    case MsgType::kStatus: return kStatusSize;
    case MsgType::kCommand: return kCommandSize;
  }
  return 0;
}

size_t encode_payload(const Message& m, uint8_t* out) {
  W w{out};
  switch (m.header.type) {
    case MsgType::kSensor: {
      const SensorFrame& s = m.sensor;
      w.u32(s.tick);
      w.u16(s.layout_version);
      w.u8(s.n_neighbors);
      w.u8(s.flags);
      w.f32s(s.obs, kObsDim);
      w.f32(s.last_reward);
      w.f32s(s.prev_action, kActDim);
      break;
    }
    case MsgType::kNeighbor: {
      const NeighborFrame& s = m.neighbor;
      w.u32(s.tick);
      w.u16(s.layout_version);
      w.u8(s.slot);
      w.u8(s.exists);
      w.u8(s.flags);
      for (uint8_t b : s.reserved) w.u8(b);
      w.f32s(s.obs, kObsDim);
      w.f32s(s.rel_pos, 3);
      w.f32s(s.rel_vel, 3);
      w.f32s(s.prev_action, kActDim);
      w.f32(s.prev_reward);
      break;
    }
    case MsgType::kSetpoint: {
      const SetpointFrame& s = m.setpoint;
      w.u32(s.tick);
      w.u8(static_cast<uint8_t>(s.status));
      w.u8(s.flags);
      w.u16(s.policy_error);
      w.f32s(s.action, kActDim);
      w.u32(s.step_us);
      w.u32(s.step_cycles);
      break;
    }
    case MsgType::kHeartbeat: {
      const Heartbeat& s = m.heartbeat;
      w.u64(s.time_us);
      w.u8(s.state);
      for (uint8_t b : s.reserved) w.u8(b);
      w.u32(s.cycles_hz);
      break;
    }
    case MsgType::kStatus:
      w.u64(m.status.uptime_us);
      put_link(w, m.status.link);
      put_app(w, m.status.app);
      break;
    case MsgType::kCommand:
      w.u8(static_cast<uint8_t>(m.command.command));
      for (uint8_t b : m.command.reserved) w.u8(b);
      w.u32(m.command.arg);
      break;
    default: return 0;
  }
  return w.n;
}

bool decode_payload(MsgType t, const uint8_t* p, size_t n, Message& out, Reject* why) {
  const size_t want = payload_size(t);
  if (want == 0) {
    *why = Reject::kType;
    return false;
  }
  if (n != want) {
    *why = Reject::kPayloadSize;
    return false;
  }
  R r{p};
  bool ok = true;
  switch (t) {
    case MsgType::kSensor: {
      SensorFrame& s = out.sensor;
      s = SensorFrame{};
      s.tick = r.u32();
      s.layout_version = r.u16();
      s.n_neighbors = r.u8();
      s.flags = r.u8();
      r.f32s(s.obs, kObsDim);
      s.last_reward = r.f32();
      r.f32s(s.prev_action, kActDim);
      ok = s.layout_version == kObsLayoutVersion && s.n_neighbors <= kMaxNeighbors &&
           (s.flags & ~kSensorEpisodeStart) == 0;
      break;
    }
    case MsgType::kNeighbor: {
      NeighborFrame& s = out.neighbor;
      s = NeighborFrame{};
      s.tick = r.u32();
      s.layout_version = r.u16();
      s.slot = r.u8();
      s.exists = r.u8();
      s.flags = r.u8();
      for (uint8_t& b : s.reserved) b = r.u8();
      r.f32s(s.obs, kObsDim);
      r.f32s(s.rel_pos, 3);
      r.f32s(s.rel_vel, 3);
      r.f32s(s.prev_action, kActDim);
      s.prev_reward = r.f32();
      ok = s.layout_version == kObsLayoutVersion && s.slot < kMaxNeighbors && s.exists <= 1 &&
           (s.flags & ~kSensorEpisodeStart) == 0;
      break;
    }
    case MsgType::kSetpoint: {
      SetpointFrame& s = out.setpoint;
      s = SetpointFrame{};
      s.tick = r.u32();
      const uint8_t st = r.u8();
      s.status = static_cast<SetpointStatus>(st);
      s.flags = r.u8();
      s.policy_error = r.u16();
      r.f32s(s.action, kActDim);
      s.step_us = r.u32();
      s.step_cycles = r.u32();
      ok = st <= static_cast<uint8_t>(SetpointStatus::kPolicyError);
      break;
    }
    case MsgType::kHeartbeat: {
      Heartbeat& s = out.heartbeat;
      s = Heartbeat{};
      s.time_us = r.u64();
      s.state = r.u8();
      for (uint8_t& b : s.reserved) b = r.u8();
      s.cycles_hz = r.u32();
      ok = s.state <= static_cast<uint8_t>(FwState::kSafe);
      break;
    }
    case MsgType::kStatus:
      out.status = StatusFrame{};
      out.status.uptime_us = r.u64();
      get_link(r, out.status.link);
      get_app(r, out.status.app);
      break;
    case MsgType::kCommand: {
      out.command = CommandFrame{};
      const uint8_t c = r.u8();
      out.command.command = static_cast<Command>(c);
      for (uint8_t& b : out.command.reserved) b = r.u8();
      out.command.arg = r.u32();
      ok = c >= static_cast<uint8_t>(Command::kResetEpisode) && c <= static_cast<uint8_t>(Command::kShutdown);
      break;
    }
  }
  if (!ok || !r.finite) {
    *why = Reject::kBadValue;
    return false;
  }
  return true;
}

}  // namespace dtppo::fw
