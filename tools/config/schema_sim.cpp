#include "schema_parts.h"

namespace dtppo::config {

// The sim.* keys; tools/cli/sim_config.cpp maps them onto sim::SimDef / sim::MapDef
// (docs/SIM.md explains each).
void add_sim_keys(Schema& s) {
  using L = std::vector<double>;
  using S = std::vector<std::string>;
  s.add("sim.physics_hz", Type::Int, std::int64_t{240}, "physics sub-step rate (Hz)");
  s.add("sim.ctrl_hz", Type::Int, std::int64_t{240},
        "DSLPIDControl rate (Hz); gym-pybullet-drones examples: 48");
  s.add("sim.decision_hz", Type::Int, std::int64_t{48}, "policy decision rate (Hz)");
  s.add("sim.speed_limit", Type::Double, 0.25, "max commanded speed (m/s); gym-pybullet-drones: 0.25");
  s.add("sim.action_mapping", Type::String, std::string("velocity_aviary"),
        "action -> velocity: velocity_aviary (gym-pybullet-drones: direction a[0:3], speed |a3|) | per_axis "
        "(speed_limit a[0:3], norm capped)");
  s.add("sim.drones", Type::Int, std::int64_t{8}, "drones per map");
  s.add("sim.arena.size", Type::DoubleList, L{10.0, 10.0, 3.0}, "arena x, y, z extent (m); z <= 30");
  s.add("sim.map.cell_size", Type::Double, 2.0, "obstacle grid cell (m); one obstacle column per cell");
  s.add("sim.map.corridor", Type::Double, 0.24, "free corridor along every cell border (m)");
  s.add("sim.map.path_margin", Type::Double, 0.04, "path clearance beyond the drone radius (m)");
  s.add("sim.map.start_z_spacing", Type::Double, 0.5, "altitude spacing of starts sharing a grid node (m)");
  s.add("sim.map.train", Type::StringList,
        S{"I-10", "I-25", "I-50", "II-10", "II-25", "II-50", "III-10", "III-25", "III-50"}, "training maps");
  s.add("sim.map.test", Type::StringList,
        S{"I-10-test", "I-50-test", "II-10-test", "II-50-test", "III-10-test", "III-50-test"},
        "unseen test maps");
  s.add("sim.sensing.horizontal_rays", Type::Int, std::int64_t{16}, "horizontal range-scan rays");
  s.add("sim.sensing.vertical_rays", Type::Bool, true, "add one ray up and one down");
  s.add("sim.sensing.ray_range", Type::Double, 2.0, "range-scan range (m)");
  s.add("sim.sensing.ray_tilt", Type::Double, 0.0,
        "degrees the ring's rays alternate above (even) and below (odd) the xy plane; 0 = a flat ring");
  s.add("sim.sensing.neighbour_range", Type::Double, 5.0, "neighbour sensing range (m)");
  s.add("sim.reward.w_trans", Type::Double, 0.45, "weight of r_trans");
  s.add("sim.reward.w_col", Type::Double, 0.30, "weight of r_col");
  s.add("sim.reward.w_free", Type::Double, 0.25, "weight of r_free");
  s.add("sim.reward.collision_penalty", Type::Double, -1.0, "r_col on a step with a contact");
  s.add("sim.reward.free_reward", Type::Double, 0.04, "r_free on a step in free space");
  s.add("sim.reward.free_distance", Type::Double, 0.3,
        "free space: nothing within this of the drone's surface (m)");
  s.add("sim.reward.goal_radius", Type::Double, 0.25, "success radius around the goal (m)");
  s.add("sim.reward.contact_penalty", Type::Double, 0.0,
        "shaping: subtracted from r on each new contact (0 = the paper's reward)");
  s.add("sim.reward.proximity_penalty", Type::Double, 0.0,
        "shaping: up to this subtracted per step near obstacles, arena faces and drones (0 = off)");
  s.add("sim.reward.proximity_distance", Type::Double, 0.3,
        "shaping: surface distance (m) below which the proximity penalty grows linearly to its maximum");
  s.add("sim.shield.enabled", Type::Bool, false,
        "onboard collision prevention between the action and the controller (sim/range_shield.h)");
  s.add("sim.shield.obstacle_margin", Type::Double, 0.04,
        "shield: clearance (m) kept beyond the drone's radius from what a ray hits");
  s.add("sim.shield.drone_margin", Type::Double, 0.08,
        "shield: clearance (m) kept beyond two radii from another drone");
  s.add("sim.shield.brake_accel", Type::Double, 2.0, "shield: braking deceleration assumed (m/s^2)");
  s.add("sim.shield.reaction_time", Type::Double, 1.0 / 3.0,
        "shield: time (s) a command is held before braking can start");
  s.add("sim.shield.lag", Type::Double, 0.2,
        "shield: time (s) the present velocity carries on before a new command takes hold");
  s.add("sim.shield.face_tolerance", Type::Double, 0.0,
        "shield: a ray hit in line with two neighbouring hits (within this, m) is held off that face's line "
        "instead of a wall square to the ray (0 = off)");
  s.add("sim.shield.circle_tolerance", Type::Double, 0.0,
        "shield: a ray hit on a circle through four consecutive ring hits (within this, m: a vertical "
        "cylinder) is held off the circle's nearest point instead of a wall square to the ray (0 = off)");
  s.add("sim.episode.max_seconds", Type::Double, 60.0, "episode time limit (s): truncation");
  s.add("sim.episode.random_starts", Type::Bool, false,
        "draw start/goal pairs from the map's slots each episode");
  s.add("sim.collision.response", Type::String, std::string("bounce"), "bounce | terminate");
  s.add("sim.episode.on_arrival", Type::String, std::string("hover"),
        "hover (keep flying at the goal) | terminate (stop at arrival)");
}

}  // namespace dtppo::config
