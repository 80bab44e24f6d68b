// Reward-weight search (`dtppo tune reward`): NLopt COBYLA over the reward
// weights and the free-space reward, each evaluation ("trial") a short training
// run scored on held-out maps. The trial itself is a callback (the CLI trains
// and evaluates through the public trainer API), so this library owns only the
// search, its log and its resumption.
//
// Search space: x = (w_trans, w_col, free_reward, free_distance) inside bounds,
// w_free = 1 - w_trans - w_col (the paper's weights sum to 1: 0.45 + 0.30 +
// 0.25), with the inequality constraint w_free >= min_w_free. COBYLA, not
// BOBYQA: it takes that constraint natively (BOBYQA has bounds only), and it
// starts from n + 1 = 5 trials (BOBYQA's quadratic model wants 2n + 1 = 9
// before it moves), which matters when one trial is a training run.
//
// Log: one JSON line per finished trial (parameters, score, metrics, seed,
// seconds, a fingerprint of the search and trial settings), flushed before the
// next trial starts, plus a CSV copy. Resuming: the optimiser is deterministic,
// so it is rerun from the start and every trial already in the log is answered
// from the log (its parameters must match exactly, or the log belongs to another
// search and it is an error) instead of being trained again. A kill loses at
// most the trial that was running.
#pragma once

#include <cstdint>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

namespace dtppo::tune {

struct RewardParams {
  double w_trans = 0.45, w_col = 0.30, w_free = 0.25;  // the paper
  double free_reward = 0.04;                           // r_free in free space
  double free_distance = 0.3;                          // m of clearance that counts as free space
};

// The search variables in order.
const std::vector<std::string>& reward_search_names();  // w_trans w_col free_reward free_distance

struct RewardSearchDef {
  std::vector<double> lo = {0.10, 0.05, 0.0, 0.05};
  std::vector<double> hi = {0.85, 0.60, 0.20, 1.00};
  RewardParams start;              // x0: the paper's weights
  double min_w_free = 0.05;        // constraint on 1 - w_trans - w_col
  double initial_step = 0.15;      // COBYLA's first step, as a fraction of each range
  int trials = 12;                 // budget: training runs (including any replayed from the log)
  double collision_weight = 0.01;  // score = success rate - collision_weight * collision steps per drone
  std::string log_path;            // JSONL; "<log>.csv" gets the CSV copy
  std::string fingerprint;  // what the trials depend on besides x (config, budgets, seed); checked on resume
};

inline RewardSearchDef DefaultRewardSearchDef() {
  return RewardSearchDef{};
}

// Throws std::invalid_argument with a one-line message (bad bounds, start
// outside the bounds, budget 0, ...).
void validate(const RewardSearchDef& d);

struct TrialMetrics {
  double success_rate = 0;  // held-out maps, per drone
  double abs_r_col = 0;     // collision steps per drone per episode
  double r_trans = 0, r_free = 0, reward = 0;
  double time_to_goal = -1;
  double train_success_rate = 0, train_mean_reward = 0;  // the last training update
  bool failed = false;  // training stopped on a non-finite loss: the trial scores kFailedScore
  std::uint64_t seed = 0;
  double seconds = 0;
};

constexpr double kFailedScore = -10.0;

struct Trial {
  int index = 0;
  RewardParams params;
  double score = 0;
  TrialMetrics metrics;
  bool replayed = false;  // answered from the log
};

struct RewardSearchResult {
  std::vector<Trial> trials;
  int best = -1;  // index into trials
  int replayed = 0;
  std::string stop_reason;
};

double trial_score(const RewardSearchDef& def, const TrialMetrics& m);

using TrialFn = std::function<TrialMetrics(const RewardParams& params, int trial)>;

// Runs (or resumes) the search. Progress lines go to `progress` if given.
// Throws std::invalid_argument for a bad definition and std::runtime_error for
// a log that cannot be read, is malformed, or belongs to another search.
RewardSearchResult run_reward_search(const RewardSearchDef& def, const TrialFn& trial,
                                     std::ostream* progress);

}  // namespace dtppo::tune
