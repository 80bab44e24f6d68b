#include "sim/world_model.h"

#include <cmath>
#include <stdexcept>

#include "sim/observation_layout.h"

namespace dtppo::sim {

int SimDef::max_decision_steps() const {
  return static_cast<int>(std::lround(episode.max_seconds * flight.rates.decision_hz));
}

void validate(const SimDef& d) {
  validate(d.flight);
  validate(d.shield);
  if (d.sensing.horizontal_rays < 0) throw std::invalid_argument("sim.sensing.horizontal_rays must be >= 0");
  if (d.sensing.rays() < 1) throw std::invalid_argument("sim.sensing: at least one ray");
  if (!(d.sensing.ray_range > 0)) throw std::invalid_argument("sim.sensing.ray_range must be > 0");
  if (!(d.sensing.ray_tilt >= 0 && d.sensing.ray_tilt <= 45))
    throw std::invalid_argument("sim.sensing.ray_tilt must be in [0, 45] degrees");
  if (!(d.sensing.neighbour_range >= 0))
    throw std::invalid_argument("sim.sensing.neighbour_range must be >= 0");
  if (!(d.reward.free_distance >= 0)) throw std::invalid_argument("sim.reward.free_distance must be >= 0");
  if (!(d.reward.goal_radius > 0)) throw std::invalid_argument("sim.reward.goal_radius must be > 0");
  if (!(d.reward.contact_penalty >= 0 && std::isfinite(d.reward.contact_penalty)))
    throw std::invalid_argument("sim.reward.contact_penalty must be finite and >= 0");
  if (!(d.reward.proximity_penalty >= 0 && std::isfinite(d.reward.proximity_penalty)))
    throw std::invalid_argument("sim.reward.proximity_penalty must be finite and >= 0");
  if (!(d.reward.proximity_distance > 0 && std::isfinite(d.reward.proximity_distance)))
    throw std::invalid_argument("sim.reward.proximity_distance must be finite and > 0");
  if (!(d.episode.max_seconds > 0) || d.max_decision_steps() < 1)
    throw std::invalid_argument("sim.episode.max_seconds must be at least one decision step");
}

std::vector<Eigen::Vector3d> ray_directions(const SensingDef& s) {
  std::vector<Eigen::Vector3d> dirs;
  const int h = s.horizontal_rays;
  const double tilt = s.ray_tilt * 3.14159265358979323846 / 180;
  for (int k = 0; k < h; ++k) {
    const double a = 2 * 3.14159265358979323846 * k / h;
    const double e = k % 2 == 0 ? tilt : -tilt;
    if (e == 0)
      dirs.emplace_back(std::cos(a), std::sin(a), 0.0);
    else
      dirs.emplace_back(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
  }
  if (s.vertical_rays) {
    dirs.emplace_back(0, 0, 1);
    dirs.emplace_back(0, 0, -1);
  }
  return dirs;
}

WorldModel::WorldModel(const SimDef& def, Map map) : def_(def), map_(std::move(map)), world_(map_) {
  validate(def_);
  if (map_.def.drone_radius != def_.flight.drone.collision_radius)
    throw std::invalid_argument("map drone_radius must equal the drone's collision_radius");
  ray_dirs_ = ray_directions(def_.sensing);
}

int WorldModel::obs_dim() const {
  return sim::obs_dim(rays());
}
int WorldModel::feature_dim() const {
  return sim::feature_dim(rays());
}

}  // namespace dtppo::sim
