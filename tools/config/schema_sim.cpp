#include "schema_parts.h"

namespace dtppo::config {

void add_sim_keys(Schema& s) {
  s.add("sim.physics_hz", Type::Int, std::int64_t{240}, "physics sub-step rate (Hz)");
  s.add("sim.ctrl_hz", Type::Int, std::int64_t{240},
        "DSLPIDControl rate (Hz); gym-pybullet-drones examples: 48");
  s.add("sim.decision_hz", Type::Int, std::int64_t{48}, "policy decision rate (Hz)");
  s.add("sim.speed_limit", Type::Double, 0.25, "max commanded speed (m/s); gym-pybullet-drones: 0.25");
}

}  // namespace dtppo::config
