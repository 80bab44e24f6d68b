// Shared helpers of the whole-model tests: a tiny config, a perturbed model, a scalar test loss.
#pragma once

#include <random>
#include <string>
#include <vector>

#include "model/layers.h"
#include "model/model.h"
#include "model/synthetic_batch.h"

namespace dtppo::trainer::test {

inline ModelConfig tiny_config(Encoder e, TemporalMode m, bool residual) {
  ModelConfig c;
  c.obs_dim = 5; c.act_dim = 2; c.n_neighbors = 2; c.d_model = 8; c.n_heads = 2; c.head_dim = 3;
  c.mlp_ratio = 2; c.n_spatial_layers = 2; c.d_temporal = 6; c.n_temporal_layers = 2; c.window = 4;
  c.head_hidden = 5; c.encoder = e; c.temporal_mode = m; c.residual = residual;
  return c;
}

inline std::string variant_name(const ModelConfig& c) {
  std::string s = to_string(c.encoder);
  if (c.encoder != Encoder::Mlp && c.encoder != Encoder::GruTemporal) s += std::string("/") + to_string(c.temporal_mode);
  s += c.residual ? "/res" : "/nores";
  return s;
}

// Init, then perturb every real parameter and the normaliser so no path is degenerate.
template <class T>
void randomize(Model<T>& m, std::uint64_t seed, double scale = 0.3) {
  m.init(seed);
  std::mt19937_64 g(seed + 99);
  std::normal_distribution<double> n(0.0, scale);
  for (const auto& e : m.table().entries())
    for (std::size_t i = 0; i < e.size; ++i) m.params[e.offset + i] += T(n(g));
  for (auto& v : m.norm_mean) v = T(0.2 * n(g));
  for (auto& v : m.norm_var) v = T(0.5 + std::fabs(n(g)));
}

// L = sum wmu.mu + sum wv.value + sum wp.pred + sum wl.logp(a | mu, log_std) + we * entropy.
struct TestLoss {
  std::vector<double> wmu, wv, wp, wl, act;
  double we = 0.1;
  TestLoss(const Outputs<double>& o, int /*act_dim*/, std::uint64_t seed) {
    std::mt19937_64 g(seed);
    std::normal_distribution<double> n(0.0, 1.0);
    auto fill = [&](std::vector<double>& v, std::size_t k) {
      v.resize(k);
      for (auto& x : v) x = n(g);
    };
    fill(wmu, o.mu.size()); fill(wv, o.value.size()); fill(wp, o.pred.size());
    fill(wl, o.value.size()); fill(act, o.mu.size());
  }
  double value(const Outputs<double>& o, const double* log_std, int A) const {
    double s = 0;
    for (std::size_t i = 0; i < wmu.size(); ++i) s += wmu[i] * o.mu[i];
    for (std::size_t i = 0; i < wv.size(); ++i) s += wv[i] * o.value[i];
    for (std::size_t i = 0; i < wp.size(); ++i) s += wp[i] * o.pred[i];
    std::vector<double> lp(wl.size());
    layers::gaussian_log_prob(lp.data(), o.mu.data(), log_std, act.data(), static_cast<int>(wl.size()), A);
    for (std::size_t i = 0; i < wl.size(); ++i) s += wl[i] * lp[i];
    return s + we * layers::gaussian_entropy(log_std, A);
  }
  OutputGrads<double> grads(const Outputs<double>& o, const double* log_std, int A) const {
    OutputGrads<double> d;
    d.dmu.assign(wmu.begin(), wmu.end()); d.dvalue.assign(wv.begin(), wv.end()); d.dpred.assign(wp.begin(), wp.end());
    d.dlog_std.assign(A, 0.0);
    layers::gaussian_log_prob_backward(d.dmu.data(), d.dlog_std.data(), wl.data(), o.mu.data(), log_std, act.data(),
                                       static_cast<int>(wl.size()), A);
    layers::gaussian_entropy_backward(d.dlog_std.data(), we, A);
    return d;
  }
};

}  // namespace dtppo::trainer::test
