// Central finite differences against analytic gradients, in double. Fourth-order stencil
// (f(-2h) - 8 f(-h) + 8 f(h) - f(2h)) / 12h, truncation O(h^4), so h = 1e-4 keeps both truncation and
// rounding error far below the 1e-6 relative tolerance.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <vector>

namespace dtppo::trainer::test {

struct GradCheckResult {
  double max_rel = 0.0;   // max |g - fd| / max(|g| + |fd|, 1e-8) over entries with |g| + |fd| > floor
  double max_abs = 0.0;   // max |g - fd| over all entries
  double max_grad = 0.0;  // max |g|
  int n_checked = 0;      // entries in max_rel
  int n_total = 0;
};

// loss(theta) -> scalar. grad = analytic gradient at theta. Entries whose |g| + |fd| is below
// rel_floor * max_j |g_j| are "numerically zero": they enter max_abs only.
template <class Vec, class GVec>
GradCheckResult gradcheck(Vec& theta, const GVec& grad,
                                 const std::function<double()>& loss, double h = 1e-4, double rel_floor = 1e-4,
                                 const std::vector<char>* skip = nullptr) {
  GradCheckResult r;
  double gmax = 0.0;
  for (double g : grad) gmax = std::max(gmax, std::fabs(g));
  const double floor = rel_floor * gmax;
  r.max_grad = gmax;
  for (std::size_t i = 0; i < theta.size(); ++i) {
    if (skip != nullptr && (*skip)[i]) continue;
    const double keep = theta[i];
    theta[i] = keep + h;
    const double lp = loss();
    theta[i] = keep - h;
    const double lm = loss();
    theta[i] = keep + 2 * h;
    const double lp2 = loss();
    theta[i] = keep - 2 * h;
    const double lm2 = loss();
    theta[i] = keep;
    const double fd = (8 * (lp - lm) - (lp2 - lm2)) / (12 * h);
    const double g = grad[i];
    const double err = std::fabs(g - fd);
    r.max_abs = std::max(r.max_abs, err);
    ++r.n_total;
    if (std::fabs(g) + std::fabs(fd) > floor) {
      r.max_rel = std::max(r.max_rel, err / std::max(std::fabs(g) + std::fabs(fd), 1e-8));
      ++r.n_checked;
    }
  }
  return r;
}

}  // namespace dtppo::trainer::test
