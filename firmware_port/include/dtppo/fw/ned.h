// The one ENU <-> NED boundary of firmware_port (PROTOCOL.md, "Frames and units").
//
// The link, the policy and the simulator use ENU world axes (x east, y north,
// z up), like gym-pybullet-drones. PX4 uses NED (x north, y east, z down) for
// vehicle_local_position and trajectory_setpoint. A PX4 port calls these
// functions where uORB topics enter or leave the flight app, and nowhere else.
#pragma once

#include <cstdint>

namespace dtppo::fw {

// The action mappings a blob's bundle names (formats/SPEC.md, header offset 116; the codes equal
// DTPPO_ACTION_MAPPING_*, checked in runtime_policy.cpp, which sees both headers).
constexpr std::uint32_t kActionMappingVelocityAviary = 0, kActionMappingPerAxis = 1;

struct Vec3f {
  float x = 0, y = 0, z = 0;
};

// (east, north, up) -> (north, east, down) and back; the map is its own inverse.
inline Vec3f ned_from_enu(Vec3f enu) {
  return {enu.y, enu.x, -enu.z};
}
inline Vec3f enu_from_ned(Vec3f ned) {
  return {ned.y, ned.x, -ned.z};
}

// A PX4 trajectory_setpoint velocity (m/s, NED) from a policy action, with the
// meaning the blob's bundle gives it (kActionMapping*):
// VelocityAviary: direction a[0:3] (ENU, normalised; zero if its norm is 0),
// speed speed_limit * |a[3]|; per-axis: speed_limit * a[0:3] (ENU), scaled back
// to speed_limit when |a[0:3]| > 1.
Vec3f px4_velocity_setpoint_ned(const float action[4], float speed_limit_mps, std::uint32_t action_mapping);

}  // namespace dtppo::fw
