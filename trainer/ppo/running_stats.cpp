#include "running_stats.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dtppo::ppo {

RunningStats::RunningStats(int dim, double initial_count)
    : mean_(static_cast<std::size_t>(dim), 0.0),
      var_(static_cast<std::size_t>(dim), 1.0),
      count_(initial_count) {
  if (dim <= 0) throw std::invalid_argument("RunningStats: dim must be positive");
}

void RunningStats::update(const double* batch, int rows) {
  if (rows <= 0) return;
  const std::size_t d = mean_.size();
  std::vector<double> m(d, 0.0), v(d, 0.0);
  for (int r = 0; r < rows; ++r)
    for (std::size_t j = 0; j < d; ++j) m[j] += batch[static_cast<std::size_t>(r) * d + j];
  for (auto& x : m) x /= rows;
  for (int r = 0; r < rows; ++r)
    for (std::size_t j = 0; j < d; ++j) {
      const double dx = batch[static_cast<std::size_t>(r) * d + j] - m[j];
      v[j] += dx * dx;
    }
  for (auto& x : v) x /= rows;  // population variance of the batch, as numpy's var()
  merge(m, v, rows);
}

void RunningStats::merge(const std::vector<double>& batch_mean, const std::vector<double>& batch_var,
                         double batch_count) {
  if (batch_mean.size() != mean_.size() || batch_var.size() != var_.size())
    throw std::invalid_argument("RunningStats::merge: dimension mismatch");
  const double total = count_ + batch_count;
  for (std::size_t j = 0; j < mean_.size(); ++j) {
    const double delta = batch_mean[j] - mean_[j];
    const double m2 =
        var_[j] * count_ + batch_var[j] * batch_count + delta * delta * count_ * batch_count / total;
    mean_[j] += delta * batch_count / total;
    var_[j] = m2 / total;
  }
  count_ = total;
}

void RunningStats::restore(std::vector<double> mean, std::vector<double> var, double count) {
  if (mean.size() != mean_.size() || var.size() != var_.size() || !(count > 0))
    throw std::invalid_argument("RunningStats::restore: saved moments do not match");
  mean_ = std::move(mean);
  var_ = std::move(var);
  count_ = count;
}

ColumnMoments column_moments(const std::vector<double>& rows, int dim,
                             const std::function<void(std::vector<double>&)>& sum_over_ranks) {
  const auto d = static_cast<std::size_t>(dim);
  const std::size_t n_rows = rows.size() / d;
  ColumnMoments m{std::vector<double>(d, 0.0), std::vector<double>(d, 0.0), std::vector<double>(d, 0.0)};
  for (std::size_t r = 0; r < n_rows; ++r)
    for (std::size_t j = 0; j < d; ++j) {
      const double x = rows[r * d + j];
      if (std::isnan(x)) continue;
      m.mean[j] += x;
      m.count[j] += 1;
    }
  if (sum_over_ranks) {
    sum_over_ranks(m.mean);
    sum_over_ranks(m.count);
  }
  for (std::size_t j = 0; j < d; ++j) m.mean[j] /= std::max(1.0, m.count[j]);
  for (std::size_t r = 0; r < n_rows; ++r)
    for (std::size_t j = 0; j < d; ++j) {
      const double x = rows[r * d + j];
      if (std::isnan(x)) continue;
      const double dx = x - m.mean[j];
      m.var[j] += dx * dx;
    }
  if (sum_over_ranks) sum_over_ranks(m.var);
  for (std::size_t j = 0; j < d; ++j) m.var[j] /= std::max(1.0, m.count[j]);
  return m;
}

}  // namespace dtppo::ppo
