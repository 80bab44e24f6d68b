#include "dtppo/fw/ned.h"

#include <cmath>

namespace dtppo::fw {

Vec3f px4_velocity_setpoint_ned(const float action[4], float speed_limit_mps, std::uint32_t action_mapping) {
  const float n = std::sqrt(action[0] * action[0] + action[1] * action[1] + action[2] * action[2]);
  if (!(n > 0.0f)) return {};
  const float k = action_mapping == kActionMappingPerAxis ? speed_limit_mps / std::fmax(1.0f, n)
                                                          : speed_limit_mps * std::fabs(action[3]) / n;
  return ned_from_enu({action[0] * k, action[1] * k, action[2] * k});
}

}  // namespace dtppo::fw
