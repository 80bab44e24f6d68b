// Running mean and variance of a vector stream (the observation normaliser,
// and reward scaling): Chan et al.'s parallel merge of batch moments, as in
// CleanRL / Stable-Baselines3 RunningMeanStd. Its mean and var become the
// model's norm.mean / norm.var, so training and flight normalise the same way.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

namespace dtppo::ppo {

class RunningStats {
 public:
  explicit RunningStats(int dim, double initial_count = 1e-4);

  // Merges a batch of `rows` vectors of length dim (row-major).
  void update(const double* batch, int rows);
  // Merges a batch given by its own moments.
  void merge(const std::vector<double>& batch_mean, const std::vector<double>& batch_var, double batch_count);

  int dim() const { return static_cast<int>(mean_.size()); }
  double count() const { return count_; }
  const std::vector<double>& mean() const { return mean_; }
  const std::vector<double>& var() const { return var_; }

  // The moments as the model's float normaliser (norm.mean, norm.var: dim() entries each).
  template <class Vec>
  void store_float(Vec& mean, Vec& var) const {
    for (std::size_t j = 0; j < mean_.size(); ++j) {
      mean[j] = static_cast<float>(mean_[j]);
      var[j] = static_cast<float>(var_[j]);
    }
  }

  // Restores saved moments (checkpoint resume).
  void restore(std::vector<double> mean, std::vector<double> var, double count);

 private:
  std::vector<double> mean_, var_;
  double count_;
};

// Per-column moments of row-major vectors of length dim whose NaN entries are absent (empty neighbour
// slots): mean, population variance and count per column. `sum_over_ranks` turns this process's
// partial sums into every rank's (nothing in one process); it is called on the sums, the counts, then
// the squared deviations.
struct ColumnMoments {
  std::vector<double> mean, var, count;
};
ColumnMoments column_moments(const std::vector<double>& rows, int dim,
                             const std::function<void(std::vector<double>&)>& sum_over_ranks = {});

}  // namespace dtppo::ppo
