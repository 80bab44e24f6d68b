#include "sim_config.h"

#include <stdexcept>

#include "sim/map_presets.h"

namespace dtppo::cli {

sim::ActionMapping action_mapping_from_config(const config::Config& cfg) {
  const std::string& name = cfg.get_string("sim.action_mapping");
  sim::ActionMapping m{};
  if (!sim::parse_action_mapping(name, &m))
    throw std::invalid_argument("sim.action_mapping must be 'velocity_aviary' or 'per_axis', got '" + name +
                                "'");
  return m;
}

sim::SimDef sim_def_from_config(const config::Config& cfg) {
  sim::SimDef d = sim::DefaultSimDef();
  d.flight.rates.physics_hz = static_cast<int>(cfg.get_int("sim.physics_hz"));
  d.flight.rates.ctrl_hz = static_cast<int>(cfg.get_int("sim.ctrl_hz"));
  d.flight.rates.decision_hz = static_cast<int>(cfg.get_int("sim.decision_hz"));
  d.flight.speed_limit = cfg.get_double("sim.speed_limit");
  d.flight.action_mapping = action_mapping_from_config(cfg);
  d.sensing.horizontal_rays = static_cast<int>(cfg.get_int("sim.sensing.horizontal_rays"));
  d.sensing.vertical_rays = cfg.get_bool("sim.sensing.vertical_rays");
  d.sensing.ray_range = cfg.get_double("sim.sensing.ray_range");
  d.sensing.ray_tilt = cfg.get_double("sim.sensing.ray_tilt");
  d.sensing.neighbour_range = cfg.get_double("sim.sensing.neighbour_range");
  d.reward.w_trans = cfg.get_double("sim.reward.w_trans");
  d.reward.w_col = cfg.get_double("sim.reward.w_col");
  d.reward.w_free = cfg.get_double("sim.reward.w_free");
  d.reward.collision_penalty = cfg.get_double("sim.reward.collision_penalty");
  d.reward.free_reward = cfg.get_double("sim.reward.free_reward");
  d.reward.free_distance = cfg.get_double("sim.reward.free_distance");
  d.reward.goal_radius = cfg.get_double("sim.reward.goal_radius");
  d.reward.contact_penalty = cfg.get_double("sim.reward.contact_penalty");
  d.reward.proximity_penalty = cfg.get_double("sim.reward.proximity_penalty");
  d.reward.proximity_distance = cfg.get_double("sim.reward.proximity_distance");
  d.shield.enabled = cfg.get_bool("sim.shield.enabled");
  d.shield.obstacle_margin = cfg.get_double("sim.shield.obstacle_margin");
  d.shield.drone_margin = cfg.get_double("sim.shield.drone_margin");
  d.shield.brake_accel = cfg.get_double("sim.shield.brake_accel");
  d.shield.reaction_time = cfg.get_double("sim.shield.reaction_time");
  d.shield.lag = cfg.get_double("sim.shield.lag");
  d.shield.face_tolerance = cfg.get_double("sim.shield.face_tolerance");
  d.shield.circle_tolerance = cfg.get_double("sim.shield.circle_tolerance");
  d.episode.max_seconds = cfg.get_double("sim.episode.max_seconds");
  d.episode.random_starts = cfg.get_bool("sim.episode.random_starts");
  const std::string& resp = cfg.get_string("sim.collision.response");
  if (resp == "bounce")
    d.episode.response = sim::CollisionResponse::Bounce;
  else if (resp == "terminate")
    d.episode.response = sim::CollisionResponse::Terminate;
  else
    throw std::invalid_argument("sim.collision.response must be 'bounce' or 'terminate', got '" + resp + "'");
  const std::string& arr = cfg.get_string("sim.episode.on_arrival");
  if (arr == "hover")
    d.episode.on_arrival = sim::ArrivalResponse::Hover;
  else if (arr == "terminate")
    d.episode.on_arrival = sim::ArrivalResponse::Terminate;
  else
    throw std::invalid_argument("sim.episode.on_arrival must be 'hover' or 'terminate', got '" + arr + "'");
  sim::validate(d);
  return d;
}

sim::MapDef map_base_from_config(const config::Config& cfg) {
  sim::MapDef m = sim::DefaultMapDef();
  const auto& size = cfg.get_doubles("sim.arena.size");
  if (size.size() != 3) throw std::invalid_argument("sim.arena.size must have 3 values (x, y, z)");
  m.arena.size_x = size[0];
  m.arena.size_y = size[1];
  m.arena.size_z = size[2];
  const auto drones = cfg.get_int("sim.drones");
  if (drones < 1 || drones > 100000)
    throw std::invalid_argument("sim.drones must be >= 1, got " + std::to_string(drones));
  m.drones = static_cast<int>(drones);
  m.cell_size = cfg.get_double("sim.map.cell_size");
  m.corridor = cfg.get_double("sim.map.corridor");
  m.path_margin = cfg.get_double("sim.map.path_margin");
  m.start_z_spacing = cfg.get_double("sim.map.start_z_spacing");
  m.drone_radius = sim::DefaultCf2x().collision_radius;
  return m;
}

sim::MapDef map_from_config(const config::Config& cfg, const std::string& name) {
  return sim::preset_map(name, map_base_from_config(cfg));
}

}  // namespace dtppo::cli
