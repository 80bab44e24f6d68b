// Reset and step of one multi-drone env: physics + control for every drone,
// collisions, rewards, termination/truncation, observations and features.
// Neither allocates; both are deterministic functions of (model, data, actions).
#pragma once

#include "sim/env_data.h"
#include "sim/world_model.h"

namespace dtppo::sim {

// Drones at rest at their starts, fresh controllers, zero histories. With
// EpisodeDef::random_starts the start/goal pairs are drawn from the map's slots
// using `episode_seed` (distinct, at least 2 (radius + margin) apart).
void env_reset(const WorldModel& m, EnvData& d, std::uint64_t episode_seed = 0);

// One policy decision step. `actions`: drones x 4 in [-1, 1] (clipped here).
// Inactive drones ignore their action. Requires !d.done.
void env_step(const WorldModel& m, EnvData& d, const double* actions);

}  // namespace dtppo::sim
