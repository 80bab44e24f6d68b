// Generalised advantage estimation over a rollout of T steps x E parallel
// drones, with termination and time-limit truncation kept apart (CleanRL /
// "37 implementation details"): a truncated step still bootstraps from the
// value of the state it reached, a terminated one does not; both cut the
// advantage chain, because the next row belongs to a new episode.
#pragma once

#include <cstdint>
#include <vector>

namespace dtppo::ppo {

struct GaeInput {
  int steps = 0;  // T
  int envs = 0;   // E (one row per drone); arrays are [T][E], row-major
  const double* rewards = nullptr;
  const double* values = nullptr;       // V(s_t)
  const double* next_values = nullptr;  // V(s_{t+1}): the state step t reached (final obs on a reset)
  const std::uint8_t* terminated = nullptr;
  const std::uint8_t* truncated = nullptr;
};

struct GaeParams {
  double gamma = 0.99;
  double lambda = 0.95;
};

// Fills advantages and returns (= advantages + values), both [T][E].
void compute_gae(const GaeInput& in, const GaeParams& p, std::vector<double>& advantages,
                 std::vector<double>& returns);

}  // namespace dtppo::ppo
