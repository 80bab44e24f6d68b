#include "gae.h"

#include <stdexcept>

namespace dtppo::ppo {

void compute_gae(const GaeInput& in, const GaeParams& p, std::vector<double>& advantages,
                 std::vector<double>& returns) {
  if (in.steps <= 0 || in.envs <= 0) throw std::invalid_argument("compute_gae: empty rollout");
  const std::size_t n = static_cast<std::size_t>(in.steps) * static_cast<std::size_t>(in.envs);
  advantages.assign(n, 0.0);
  returns.assign(n, 0.0);
  for (int e = 0; e < in.envs; ++e) {
    double next_adv = 0.0;  // advantage of step t+1 of the same episode
    for (int t = in.steps - 1; t >= 0; --t) {
      const std::size_t i =
          static_cast<std::size_t>(t) * static_cast<std::size_t>(in.envs) + static_cast<std::size_t>(e);
      const bool term = in.terminated[i] != 0;
      const bool done = term || in.truncated[i] != 0;
      const double bootstrap = term ? 0.0 : p.gamma * in.next_values[i];
      const double delta = in.rewards[i] + bootstrap - in.values[i];
      const double adv = delta + (done ? 0.0 : p.gamma * p.lambda * next_adv);
      advantages[i] = adv;
      returns[i] = adv + in.values[i];
      next_adv = adv;
    }
  }
}

}  // namespace dtppo::ppo
