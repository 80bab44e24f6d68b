// The constant definition of a multi-drone simulation (everything but the map):
// flight (drone, controller, rates, speed limit), sensing, reward, episode rules.
// Box2D-style: plain structs with defaults; validate() names the bad field.
#pragma once

#include <cstdint>

#include "sim/quad_flight.h"
#include "sim/range_shield.h"

namespace dtppo::sim {

struct SensingDef {
  int horizontal_rays = 16;   // evenly spaced in the world xy plane, the first along +x
  bool vertical_rays = true;  // + one straight up and one straight down
  double ray_range = 2.0;     // m; a ray that hits nothing reads ray_range
  // Degrees the ring's rays alternate above and below the xy plane (even rays up, odd rays down), so
  // the ring also sees the edges of shapes just above or below the drone (scene III's floating blocks,
  // low boxes); 0 = a flat ring.
  double ray_tilt = 0.0;
  double neighbour_range = 5.0;  // m; neighbours farther than this are absent

  int rays() const { return horizontal_rays + (vertical_rays ? 2 : 0); }
};

struct RewardDef {
  double w_trans = 0.45, w_col = 0.30, w_free = 0.25;
  double collision_penalty = -1.0;  // r_col on a decision step with any contact
  double free_reward = 0.04;        // r_free on a decision step in free space
  // Free space: no contact, and every obstacle, arena face and other drone at
  // least free_distance beyond the drone's own radius.
  double free_distance = 0.3;
  double goal_radius = 0.25;  // m; success = centre within goal_radius of the goal
  // Shaping for obstacle avoidance, added to r outside the paper's three terms (0 = the paper's reward;
  // the paper's metrics never include them). A one-off penalty on each new contact (a contact in a
  // decision step whose previous step had none), and a proximity penalty that grows linearly from 0 at
  // proximity_distance to proximity_penalty at contact, on the drone's surface distance to the nearest
  // obstacle, arena face or other drone.
  double contact_penalty = 0;       // > 0 subtracts this on each new contact
  double proximity_penalty = 0;     // > 0 subtracts up to this per decision step
  double proximity_distance = 0.3;  // m beyond the drone's radius
};

enum class CollisionResponse : std::uint8_t { Bounce, Terminate };

// What reaching the goal does. Hover: the drone keeps flying (and keeps earning the paper's near-goal
// term max(0, 2 - d^2)); the episode ends when every drone has arrived or the time limit hits, and the
// drones still flying then are truncated, not terminated. Terminate: the drone stops at arrival. With the
// paper's reward, Terminate makes arriving worse than hovering just outside the goal radius (it forfeits
// up to 0.9 per step of near-goal reward), so a policy trained that way learns not to arrive.
enum class ArrivalResponse : std::uint8_t { Hover, Terminate };

struct EpisodeDef {
  double max_seconds = 60;  // time limit (truncation, not termination)
  CollisionResponse response = CollisionResponse::Bounce;
  ArrivalResponse on_arrival = ArrivalResponse::Hover;
  // Draw the drones' start/goal pairs from Map::slot_starts at every reset
  // (seeded by the reset's episode seed) instead of using Map::starts.
  bool random_starts = false;
};

struct SimDef {
  FlightDef flight = DefaultFlightDef();
  SensingDef sensing;
  RewardDef reward;
  EpisodeDef episode;
  RangeShieldDef shield;  // onboard collision prevention between the action and the controller

  int max_decision_steps() const;
};

inline SimDef DefaultSimDef() {
  return SimDef{};
}
void validate(const SimDef& d);

}  // namespace dtppo::sim
