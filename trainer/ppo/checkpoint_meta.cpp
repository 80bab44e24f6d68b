#include "ppo/checkpoint_meta.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

#include "sim/velocity_action.h"

namespace dtppo::ppo {

trainer::CheckpointMeta flight_metadata(const TrainDef& d, const sim::WorldModel& m) {
  trainer::CheckpointMeta meta;
  meta.decision_hz = d.sim.flight.rates.decision_hz;
  meta.speed_limit = d.sim.flight.speed_limit;
  meta.action_mapping = sim::action_mapping_name(d.sim.flight.action_mapping);
  meta.config_json = d.config_text;
  if (d.sim.shield.enabled) {
    // What `dtppo convert` puts in the blob, so the drone flies the shield the policy was trained
    // behind (formats/SPEC.md, "Range shield").
    const sim::RangeShieldDef& sh = d.sim.shield;
    nlohmann::json rays = nlohmann::json::array();
    for (const auto& r : m.ray_dirs()) rays.push_back({r[0], r[1], r[2]});
    meta.extra["shield"] = nlohmann::json{
        {"obstacle_margin", sh.obstacle_margin},
        {"drone_margin", sh.drone_margin},
        {"brake_accel", sh.brake_accel},
        {"reaction_time", sh.reaction_time},
        {"lag", sh.lag},
        {"passes", sh.passes},
        {"face_tolerance", sh.face_tolerance},
        {"circle_tolerance", sh.circle_tolerance},
        {"radius", d.sim.flight.drone.collision_radius},
        {"range", d.sim.sensing.ray_range},
        {"rays", rays}}.dump();
  }
  return meta;
}

const std::string& resumable_trainer_state(const trainer::Checkpoint& c, const trainer::ModelConfig& model,
                                           const std::string& path) {
  if (c.model.config() != model) throw std::runtime_error(path + ": its model config differs from the run's");
  if (!c.has_optimizer)
    throw std::runtime_error(path + ": holds no optimizer state (not a training checkpoint)");
  const auto it = c.meta.extra.find("trainer_state");
  if (it == c.meta.extra.end()) throw std::runtime_error(path + ": holds no trainer state");
  return it->second;
}

}  // namespace dtppo::ppo
