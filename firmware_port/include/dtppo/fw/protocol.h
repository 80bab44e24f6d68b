// The DTPPO link protocol, version 1 (PROTOCOL.md is the normative text).
//
// Wire frame (before COBS):  header (12 bytes) | payload (payload_len bytes) | CRC-32C (4 bytes)
//   header: u8 version, u8 type, u16 payload_len, u16 session, u16 reserved (0), u32 seq
// All integers little-endian, floats IEEE-754 binary32 little-endian. The CRC
// covers header and payload. On the byte stream each frame is COBS-encoded and
// followed by one 0x00 delimiter.
//
// Frame of reference: ENU world axes (x east, y north, z up), metres, m/s,
// seconds, as the simulator (gym-pybullet-drones convention). Actions are the
// policy's VelocityAviary action in [-1, 1]^4 (direction a[0:3] in ENU, speed
// fraction |a[3]|). The only conversion to NED lives in ned.h.
//
// The message structs are flat (PX4 uORB style): fixed-size fields, no pointers.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dtppo/formats/policy_input.h"

namespace dtppo::fw {

constexpr uint8_t kProtocolVersion = 1;
// Layout version of the observation vector carried by sensor and neighbour frames: the policy-input
// contract's (dtppo/formats/policy_input.h); frames carry the 18-ray observation (91 floats).
constexpr uint16_t kObsLayoutVersion = static_cast<uint16_t>(formats::kObsLayoutVersion);
constexpr int kObsDim = formats::obs_dim(18);
constexpr int kActDim = formats::kActionDim;
constexpr int kMaxNeighbors = formats::kNeighbours;
static_assert(kObsDim == 91, "the link frames carry 91 floats");

constexpr size_t kHeaderSize = 12;
constexpr size_t kCrcSize = 4;
constexpr size_t kMaxPayload = 512;
constexpr size_t kMaxRawFrame = kHeaderSize + kMaxPayload + kCrcSize;

enum class MsgType : uint8_t {
  kSensor = 0x01,     // peer -> fw: own observation of one decision tick
  kNeighbor = 0x02,   // peer -> fw: one neighbour slot of one decision tick
  kSetpoint = 0x03,   // fw -> peer: the action for a tick
  kHeartbeat = 0x04,  // both ways
  kStatus = 0x05,     // fw -> peer: counters
  kCommand = 0x06,    // peer -> fw: episode reset, status request, shutdown
};

// Sensor frame flags.
constexpr uint8_t kSensorEpisodeStart = 0x01;  // first step of an episode: reset the policy first

struct SensorFrame {
  uint32_t tick = 0;  // decision index in the episode (strictly increasing)
  uint16_t layout_version = kObsLayoutVersion;
  uint8_t n_neighbors = 0;          // neighbour frames sent for this tick (slots 0..n-1), 0..4
  uint8_t flags = 0;                // kSensorEpisodeStart
  float obs[kObsDim] = {};          // own observation, ENU, sim units (layout_version)
  float last_reward = 0;            // r_{t-1} (0 at the first step)
  float prev_action[kActDim] = {};  // a_{t-1} as executed, in [-1, 1] (0 at the first step)
};

struct NeighborFrame {
  uint32_t tick = 0;  // the tick of the sensor frame it belongs to
  uint16_t layout_version = kObsLayoutVersion;
  uint8_t slot = 0;    // 0 = nearest, .. kMaxNeighbors-1
  uint8_t exists = 0;  // 1 present, 0 padding (all other fields 0)
  uint8_t flags = 0;   // kSensorEpisodeStart: same meaning as in the sensor frame
  uint8_t reserved[3] = {};
  float obs[kObsDim] = {};          // the neighbour's own observation
  float rel_pos[3] = {};            // p_k - p_i, ENU, m
  float rel_vel[3] = {};            // v_k - v_i, ENU, m/s
  float prev_action[kActDim] = {};  // a_{t-1} of the neighbour
  float prev_reward = 0;            // r_{t-1} of the neighbour
};

enum class SetpointStatus : uint8_t {
  kOk = 0,           // the policy decided this action
  kHold = 1,         // inputs of the tick incomplete (a neighbour frame missing): last action repeated
  kSafeTimeout = 2,  // link timeout: safe action (zero velocity)
  kPolicyError = 3,  // the policy returned an error: safe action
};

struct SetpointFrame {
  uint32_t tick = 0;  // the tick it answers (last tick seen for kSafeTimeout)
  SetpointStatus status = SetpointStatus::kOk;
  uint8_t flags = 0;           // reserved, 0
  uint16_t policy_error = 0;   // the policy's error code for kPolicyError
  float action[kActDim] = {};  // ENU VelocityAviary action in [-1, 1]; zeros = zero velocity
  uint32_t step_us = 0;        // policy step duration, HAL microseconds
  uint32_t step_cycles = 0;    // policy step duration, HAL cycle counter (0 if none)
};

enum class FwState : uint8_t { kBoot = 0, kRun = 1, kSafe = 2 };

struct Heartbeat {
  uint64_t time_us = 0;  // sender's monotonic clock
  uint8_t state = 0;     // FwState for the firmware; 0 from the peer
  uint8_t reserved[3] = {};
  uint32_t cycles_hz = 0;  // frequency of step_cycles (0 if none)
};

enum class Command : uint8_t {
  kResetEpisode = 1,   // reset the policy's temporal state and the tick order
  kRequestStatus = 2,  // answer with a status frame
  kShutdown = 3,       // send a status frame, then stop (bare metal: semihosting exit)
};

struct CommandFrame {
  Command command = Command::kRequestStatus;
  uint8_t reserved[3] = {};
  uint32_t arg = 0;
};

// Why a frame was rejected. The order is the wire order of the status frame.
enum class Reject : uint8_t {
  kCobs = 0,     // not valid COBS
  kTruncated,    // shorter than header + CRC, or than header.payload_len says
  kOversized,    // more bytes than kMaxRawFrame before the delimiter, or payload_len > kMaxPayload
  kTrailing,     // longer than header.payload_len says
  kCrc,          // CRC mismatch (corrupted)
  kVersion,      // unknown protocol version
  kType,         // unknown message type
  kPayloadSize,  // payload_len not the size of the type
  kBadValue,     // a field out of range (NaN/Inf float, slot, layout, enum value)
  kDuplicate,    // same session and seq as the last accepted frame
  kOutOfOrder,   // same session, seq older than the last accepted frame
  kStale,        // application level: tick not newer than the last decided tick
  kUnexpected,   // a message type this side does not accept
  kCount
};
const char* reject_name(Reject r);

// Application counters of the firmware (sent in the status frame).
struct AppCounters {
  uint32_t decisions = 0;  // policy steps that produced kOk setpoints
  uint32_t holds = 0;      // ticks skipped for missing neighbour frames
  uint32_t policy_errors = 0;
  uint32_t missed_deadlines = 0;  // decisions whose input-to-setpoint time exceeded the deadline
  uint32_t worst_step_us = 0;
  uint32_t worst_step_cycles = 0;
  uint32_t last_step_cycles = 0;
  uint32_t link_timeouts = 0;   // transitions into the safe state
  uint32_t safe_setpoints = 0;  // kSafeTimeout setpoints sent
  uint32_t heartbeats_rx = 0;
  uint32_t tx_errors = 0;  // HAL link_write failures
};

// Link counters of one receiving side.
struct LinkCounters {
  uint32_t ok = 0;  // frames accepted
  uint32_t rejected[static_cast<int>(Reject::kCount)] = {};
  uint32_t lost = 0;      // gaps in seq (frames never seen)
  uint32_t sessions = 0;  // session starts seen
  uint32_t rejected_total() const {
    uint32_t s = 0;
    for (uint32_t v : rejected) s += v;
    return s;
  }
};

struct StatusFrame {
  uint64_t uptime_us = 0;
  LinkCounters link;
  AppCounters app;
};

struct Header {
  uint8_t version = kProtocolVersion;
  MsgType type = MsgType::kHeartbeat;
  uint16_t payload_len = 0;
  uint16_t session = 0;
  uint32_t seq = 0;
};

// One decoded message: the header and the payload of its type.
struct Message {
  Header header;
  union {
    SensorFrame sensor;
    NeighborFrame neighbor;
    SetpointFrame setpoint;
    Heartbeat heartbeat;
    StatusFrame status;
    CommandFrame command;
  };
  Message() : sensor() {}
};

// Exact payload size of a type on the wire (0 for an unknown type).
size_t payload_size(MsgType t);

// Serialises the payload of `m` (per m.header.type) into `out` (>= kMaxPayload).
// Returns the byte count, 0 for an unknown type.
size_t encode_payload(const Message& m, uint8_t* out);

// Parses a payload of type `t`. Returns false (and sets *why) on a bad length
// or a bad value; `out` is then unspecified.
bool decode_payload(MsgType t, const uint8_t* p, size_t n, Message& out, Reject* why);

}  // namespace dtppo::fw
