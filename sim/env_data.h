// The mutable data of one env (MuJoCo's mjData): drone states, controller
// integrals, histories, outputs of the last step and scratch. All buffers are
// sized by make_env_data(); reset and step only write into them.
#pragma once

#include <cstdint>
#include <vector>

#include "sim/collision_world.h"
#include "sim/dsl_pid_control.h"
#include "sim/episode_metrics.h"
#include "sim/quad_state.h"

namespace dtppo::sim {

class WorldModel;

struct DroneData {
  QuadState state;
  DslPidState ctrl;
  double prev_action[4] = {0, 0, 0, 0};  // a_{t-1}, as executed (clipped)
  double prev_reward = 0;                // r_{t-1}
  double prev_dist = 0;                  // d_{t-1}
  bool prev_collided = false;            // a contact in the previous decision step (contact onsets)
  bool active = true;                    // false after arrival or a terminating collision
  bool in_goal = false;                  // scratch: came within goal_radius during this decision step
  DroneEpisodeStats stats;
};

struct EnvData {
  std::vector<DroneData> drones;
  std::vector<double> action_history;  // drones x kActionHistory x 4, oldest first
  // Outputs of the last reset/step, drone-major.
  std::vector<double> obs;                     // drones x obs_dim
  std::vector<double> features;                // drones x feature_dim
  std::vector<double> reward;                  // drones
  std::vector<double> r_trans, r_col, r_free;  // drones, the unweighted parts
  std::vector<std::uint8_t> terminated;        // this step: arrived, or collided in terminate mode
  std::vector<std::uint8_t> truncated;         // this step: time limit while still flying
  std::vector<std::uint8_t> collided;          // this step: any contact
  std::vector<std::uint8_t> drone_contact;     // this step: a contact with another drone (a subset)
  std::vector<Eigen::Vector3d> starts, goals;  // this episode's, one per drone
  int step = 0;
  bool done = false;       // every drone terminated or truncated
  EpisodeMetrics metrics;  // valid once done
  // Scratch.
  std::vector<Contact> contacts;
  std::vector<Eigen::Vector3d> step_start;  // drone positions before a control step
  std::vector<std::uint8_t> acting;         // drones active at the start of the step
  std::vector<int> neighbour_idx;
  std::vector<double> neighbour_d2;
  std::vector<int> slot_order;
};

EnvData make_env_data(const WorldModel& m);

}  // namespace dtppo::sim
