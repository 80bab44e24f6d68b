// The paper's per-episode metrics, per drone and averaged over the drones.
#pragma once

namespace dtppo::sim {

struct DroneEpisodeStats {
  double sum_r_trans = 0;    // sum of r_trans (unweighted)
  double sum_abs_r_col = 0;  // sum of |r_col| (unweighted)
  double sum_r_free = 0;     // sum of r_free (unweighted)
  double sum_reward = 0;     // sum of the weighted total r
  int collision_steps = 0;   // decision steps with a contact
  bool success = false;      // reached the goal radius
  double time_to_goal = -1;  // s, -1 when not reached
  // A contact (obstacle, arena or drone) in a decision step that ended before the drone had arrived: on
  // hardware the flight is over. Contacts after arrival do not count (the flight's task is done).
  bool crashed = false;
  bool crashed_into_drone = false;  // the crashing step's contacts included another drone
};

struct EpisodeMetrics {
  int drones = 0;
  int steps = 0;           // decision steps the episode lasted
  bool truncated = false;  // ended by the time limit
  double mean_r_trans = 0, mean_abs_r_col = 0, mean_r_free = 0, mean_reward = 0;
  double success_rate = 0;
  // Reached the goal without a single contact in the episode. Under the default `bounce` response a drone
  // can slide along obstacles to its goal; this is the stricter number.
  double collision_free_success_rate = 0;
  double mean_time_to_goal = -1;  // over the drones that arrived; -1 when none did
  double mean_collision_steps = 0;
  // The flight outcomes under crash semantics, fractions of the drones that sum to 1: arrived before any
  // contact (the headline), crashed (a contact before arrival), timed out (neither: deadlock or too slow).
  // Under `terminate` a crash ends the flight; under `bounce` the drone flies on, but the flight counts as
  // crashed even if it later arrives. collision_free_success_rate is the first of the three.
  double crash_rate = 0, timeout_rate = 0;
  // The part of crash_rate whose crashing step touched another drone (the rest hit only obstacles or the
  // arena): tells a policy that cannot see the pillars from one that cannot share the sky.
  double crash_drone_rate = 0;
  int collision_free_arrivals = 0;  // drones
  double sum_time_to_goal_cf = 0;   // s, summed over the collision-free arrivals
};

}  // namespace dtppo::sim
