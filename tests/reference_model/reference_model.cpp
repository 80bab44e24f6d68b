#include "reference_model.h"

#include <cmath>
#include <stdexcept>

#include "dtppo/formats/tensors.h"

namespace dtppo::reference {

namespace {

using formats::feat_dim;
using formats::has_spatial;
using formats::has_temporal_transformer;
using formats::inner_dim;
using formats::n_agents;

Vec add(const Vec& a, const Vec& b) {
  Vec r(a.size());
  for (size_t i = 0; i < a.size(); ++i) r[i] = a[i] + b[i];
  return r;
}

Vec layer_norm(const Vec& x, const Vec& g, const Vec& b) {
  double mean = 0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(x.size());
  double var = 0;
  for (double v : x) var += (v - mean) * (v - mean);
  var /= static_cast<double>(x.size());
  Vec y(x.size());
  for (size_t i = 0; i < x.size(); ++i) y[i] = g[i] * (x[i] - mean) / std::sqrt(var + 1e-5) + b[i];
  return y;
}

double gelu(double x) {
  return 0.5 * x * (1.0 + std::tanh(std::sqrt(2.0 / M_PI) * (x + 0.044715 * x * x * x)));
}
double sigm(double x) {
  return 1.0 / (1.0 + std::exp(-x));
}

Vec slice(const Vec& v, size_t begin, size_t n) {
  return Vec(v.begin() + begin, v.begin() + begin + n);
}

}  // namespace

Model::Model(const ModelConfig& cfg, Weights w) : cfg_(cfg), w_(std::move(w)) {
  if (formats::validate_config(cfg) != 0) throw std::runtime_error("reference: invalid model config");
  formats::for_each_tensor(cfg, [&](std::uint32_t, const formats::TensorSpec& s) {
    auto it = w_.find(s.name);
    if (it == w_.end()) throw std::runtime_error(std::string("reference: missing tensor ") + s.name);
    if (it->second.size() != formats::spec_numel(s))
      throw std::runtime_error(std::string("reference: wrong size of tensor ") + s.name);
  });
}

const Vec& Model::w(const std::string& name) const {
  auto it = w_.find(name);
  if (it == w_.end()) throw std::runtime_error("reference: no tensor " + name);
  return it->second;
}

// y = W x + b with W [out, in] row-major.
Vec Model::linear(const std::string& wn, const std::string& bn, const Vec& x) const {
  const Vec& W = w(wn);
  const Vec& b = w(bn);
  const size_t out = b.size(), in = x.size();
  if (W.size() != out * in) throw std::runtime_error("reference: shape mismatch in " + wn);
  Vec y(out);
  for (size_t o = 0; o < out; ++o) {
    double s = b[o];
    for (size_t i = 0; i < in; ++i) s += W[o * in + i] * x[i];
    y[o] = s;
  }
  return y;
}

std::vector<Vec> Model::normalise(const StepInput& in) const {
  const size_t fd = feat_dim(cfg_), od = cfg_.obs_dim;
  const Vec& mean = w("norm.mean");
  const Vec& var = w("norm.var");
  std::vector<Vec> x(n_agents(cfg_), Vec(fd, 0.0));
  for (size_t k = 0; k < x.size() && k < in.size(); ++k) {
    if (!in[k].exists) continue;
    Vec raw(fd, 0.0);
    for (size_t i = 0; i < od; ++i) raw[i] = in[k].obs[i];
    for (size_t i = 0; i < 3; ++i) {
      raw[od + i] = in[k].rel_pos[i];
      raw[od + 3 + i] = in[k].rel_vel[i];
    }
    const size_t n = k == 0 ? od : fd;  // the self agent's last 6 entries stay exactly 0
    for (size_t i = 0; i < n; ++i)
      x[k][i] = std::min(10.0, std::max(-10.0, (raw[i] - mean[i]) / std::sqrt(var[i] + 1e-8)));
  }
  return x;
}

// Pre-LN block; allowed[q][k]: query q may attend key k.
std::vector<Vec> Model::block(const std::string& p, const std::vector<Vec>& X,
                              const std::vector<std::vector<bool>>& allowed) const {
  const size_t T = X.size(), H = cfg_.n_heads, hd = cfg_.head_dim;
  std::vector<Vec> Q(T), K(T), V(T), Xn(T);
  for (size_t t = 0; t < T; ++t) {
    Xn[t] = layer_norm(X[t], w(p + "ln1.g"), w(p + "ln1.b"));
    Q[t] = linear(p + "attn.wq", p + "attn.bq", Xn[t]);
    K[t] = linear(p + "attn.wk", p + "attn.bk", Xn[t]);
    V[t] = linear(p + "attn.wv", p + "attn.bv", Xn[t]);
  }
  std::vector<Vec> out(T);
  for (size_t q = 0; q < T; ++q) {
    Vec O(H * hd, 0.0);
    bool any = false;
    for (size_t k = 0; k < T; ++k) any = any || allowed[q][k];
    if (any) {
      for (size_t h = 0; h < H; ++h) {
        std::vector<double> s(T, -INFINITY);
        double mx = -INFINITY;
        for (size_t k = 0; k < T; ++k) {
          if (!allowed[q][k]) continue;
          double d = 0;
          for (size_t i = 0; i < hd; ++i) d += Q[q][h * hd + i] * K[k][h * hd + i];
          s[k] = d / std::sqrt(static_cast<double>(hd));
          mx = std::max(mx, s[k]);
        }
        double sum = 0;
        for (size_t k = 0; k < T; ++k) {
          s[k] = allowed[q][k] ? std::exp(s[k] - mx) : 0.0;
          sum += s[k];
        }
        for (size_t k = 0; k < T; ++k)
          for (size_t i = 0; i < hd; ++i) O[h * hd + i] += s[k] / sum * V[k][h * hd + i];
      }
    }
    // (a query with no key at all is a masked slot whose output nobody reads)
    Vec x1 = add(X[q], linear(p + "attn.wo", p + "attn.bo", O));
    Vec hid = linear(p + "mlp.w1", p + "mlp.b1", layer_norm(x1, w(p + "ln2.g"), w(p + "ln2.b")));
    for (double& v : hid) v = gelu(v);
    out[q] = add(x1, linear(p + "mlp.w2", p + "mlp.b2", hid));
  }
  return out;
}

Vec Model::concat(const StepInput& in) const {
  const std::vector<Vec> x = normalise(in);
  Vec c;
  for (size_t k = 0; k < n_agents(cfg_); ++k) {
    const bool e = k < in.size() && in[k].exists;
    c.insert(c.end(), x[k].begin(), x[k].end());
    for (size_t i = 0; i < cfg_.act_dim; ++i) c.push_back(e ? in[k].prev_action[i] : 0.0);
    c.push_back(e ? in[k].prev_reward : 0.0);
    c.push_back(e ? 1.0 : 0.0);
  }
  return c;
}

Vec Model::spatial(const StepInput& in) const {
  if (cfg_.encoder == DTPPO_ENCODER_NO_SPATIAL) return linear("ns.in.w", "ns.in.b", concat(in));
  const size_t d = cfg_.d_model, na = n_agents(cfg_), T = 1 + 3 * na;
  const std::vector<Vec> x = normalise(in);
  const Vec& E = w("sp.exists");
  const Vec& pos = w("sp.pos");
  std::vector<Vec> X(T);
  std::vector<bool> key_ok(T, true);
  X[0] = w("sp.dec");
  for (size_t k = 0; k < na; ++k) {
    const bool e = k < in.size() && in[k].exists;
    const Vec Ek = slice(E, e ? d : 0, d);
    Vec a(cfg_.act_dim, 0.0);
    if (e) a = in[k].prev_action;
    const double r = e ? in[k].prev_reward : 0.0;
    X[1 + 3 * k] = add(linear("sp.in_o.w", "sp.in_o.b", x[k]), Ek);
    X[2 + 3 * k] = add(linear("sp.in_a.w", "sp.in_a.b", a), Ek);
    X[3 + 3 * k] = linear("sp.in_r.w", "sp.in_r.b", Vec{r});
    for (size_t t = 1; t <= 3; ++t) key_ok[3 * k + t] = e;
  }
  for (size_t t = 0; t < T; ++t) X[t] = add(X[t], slice(pos, t * d, d));
  std::vector<std::vector<bool>> allowed(T, key_ok);
  for (uint32_t j = 0; j < cfg_.n_spatial_layers; ++j)
    X = block("sp.blk" + std::to_string(j) + ".", X, allowed);
  return layer_norm(X[0], w("sp.lnf.g"), w("sp.lnf.b"));
}

// Window mode: L right-aligned slots, the ones before the episode start masked.
Vec Model::temporal_window(const std::vector<Vec>& h) const {
  const size_t L = cfg_.window, dt = cfg_.d_temporal, t = h.size() - 1;
  std::vector<Vec> X(L, Vec(dt, 0.0));
  std::vector<bool> present(L, false);
  for (size_t p = 0; p < L; ++p) {
    // slot p holds step s = t - (L-1-p)
    if (t + p + 1 < L) continue;
    const size_t s = t + p + 1 - L;
    present[p] = true;
    X[p] = add(linear("tp.in.w", "tp.in.b", h[s]), slice(w("tp.pos"), p * dt, dt));
  }
  std::vector<std::vector<bool>> allowed(L, present);
  for (uint32_t j = 0; j < cfg_.n_temporal_layers; ++j)
    X = block("tp.blk" + std::to_string(j) + ".", X, allowed);
  return layer_norm(X[L - 1], w("tp.lnf.g"), w("tp.lnf.b"));
}

// Causal mode: one token per step since the episode start, ring-slot positions,
// banded causal attention (s - L < s' <= s) in every layer, full recomputation.
Vec Model::temporal_causal(const std::vector<Vec>& h) const {
  const size_t L = cfg_.window, dt = cfg_.d_temporal, n = h.size();
  std::vector<Vec> X(n);
  for (size_t s = 0; s < n; ++s)
    X[s] = add(linear("tp.in.w", "tp.in.b", h[s]), slice(w("tp.pos"), (s % L) * dt, dt));
  std::vector<std::vector<bool>> allowed(n, std::vector<bool>(n, false));
  for (size_t s = 0; s < n; ++s)
    for (size_t k = 0; k <= s; ++k) allowed[s][k] = k + L > s;
  for (uint32_t j = 0; j < cfg_.n_temporal_layers; ++j)
    X = block("tp.blk" + std::to_string(j) + ".", X, allowed);
  return layer_norm(X[n - 1], w("tp.lnf.g"), w("tp.lnf.b"));
}

Vec Model::gru(const std::vector<Vec>& h) const {
  const size_t L = cfg_.window, dt = cfg_.d_temporal, t = h.size() - 1;
  const size_t first = t + 1 > L ? t + 1 - L : 0;
  Vec g(dt, 0.0);
  for (size_t s = first; s <= t; ++s) {
    const Vec gi = linear("gru.w_ih", "gru.b_ih", h[s]);
    const Vec gh = linear("gru.w_hh", "gru.b_hh", g);
    Vec next(dt);
    for (size_t k = 0; k < dt; ++k) {
      const double r = sigm(gi[k] + gh[k]);
      const double z = sigm(gi[dt + k] + gh[dt + k]);
      const double nn = std::tanh(gi[2 * dt + k] + r * gh[2 * dt + k]);
      next[k] = (1 - z) * nn + z * g[k];
    }
    g = next;
  }
  return g;
}

Vec Model::encode(const std::vector<StepInput>& episode) const {
  if (episode.empty()) throw std::runtime_error("reference: empty episode");
  if (cfg_.encoder == DTPPO_ENCODER_MLP) {
    Vec hid = linear("mlp_enc.w1", "mlp_enc.b1", concat(episode.back()));
    for (double& v : hid) v = gelu(v);
    return linear("mlp_enc.w2", "mlp_enc.b2", hid);
  }
  std::vector<Vec> h;
  for (const auto& step : episode) h.push_back(spatial(step));
  if (cfg_.encoder == DTPPO_ENCODER_GRU_TEMPORAL) return gru(h);
  return cfg_.temporal_mode == DTPPO_TEMPORAL_CAUSAL ? temporal_causal(h) : temporal_window(h);
}

Vec Model::mu(const std::vector<StepInput>& episode) const {
  Vec z = encode(episode);
  if (cfg_.residual != 0u) {
    const Vec s = slice(normalise(episode.back())[0], 0, cfg_.obs_dim);
    z = add(z, linear("res.w", "res.b", s));
  }
  Vec hid = linear("actor.w1", "actor.b1", z);
  for (double& v : hid) v = std::tanh(v);
  return linear("actor.w2", "actor.b2", hid);
}

Vec Model::action(const std::vector<StepInput>& episode) const {
  Vec a = mu(episode);
  for (double& v : a) v = std::min(1.0, std::max(-1.0, v));
  return a;
}

std::vector<std::int64_t> extra_shape(const ModelConfig& c, const std::string& name) {
  const std::int64_t dt = c.d_temporal, hh = c.head_hidden, na = n_agents(c);
  if (name == "critic.w1") return {hh, dt};
  if (name == "critic.b1") return {hh};
  if (name == "critic.w2") return {1, hh};
  if (name == "critic.b2") return {1};
  if (name == "actor.log_std") return {static_cast<std::int64_t>(c.act_dim)};
  if (name == "pred.w1") return {hh, dt + na * (c.act_dim + 1)};
  if (name == "pred.b1") return {hh};
  if (name == "pred.w2") return {dt, hh};
  if (name == "pred.b2") return {dt};
  throw std::runtime_error("reference: no extra tensor " + name);
}

Weights random_weights(const ModelConfig& cfg, std::uint32_t seed, bool extras) {
  std::mt19937 rng(seed);
  Weights w;
  auto fill = [&](const std::string& name, const std::vector<std::int64_t>& shape) {
    size_t n = 1;
    for (auto s : shape) n *= static_cast<size_t>(s);
    const double in = shape.size() == 2 ? static_cast<double>(shape[1]) : static_cast<double>(shape[0]);
    Vec v(n);
    const auto ends = [&](const char* suf) {
      return name.size() >= std::string(suf).size() &&
             name.compare(name.size() - std::string(suf).size(), std::string::npos, suf) == 0;
    };
    if (name == "norm.var") {
      std::uniform_real_distribution<double> u(0.5, 2.0);
      for (auto& x : v) x = u(rng);
    } else if (name == "norm.mean") {
      std::uniform_real_distribution<double> u(-0.5, 0.5);
      for (auto& x : v) x = u(rng);
    } else if (ends(".g")) {
      std::uniform_real_distribution<double> u(0.8, 1.2);
      for (auto& x : v) x = u(rng);
    } else if (shape.size() == 1 || name == "sp.pos" || name == "tp.pos" || name == "sp.exists") {
      std::uniform_real_distribution<double> u(-0.1, 0.1);
      for (auto& x : v) x = u(rng);
    } else {
      const double a = 1.0 / std::sqrt(in);
      std::uniform_real_distribution<double> u(-a, a);
      for (auto& x : v) x = u(rng);
    }
    // Round to float so that f32 runtime and double reference see identical weights.
    for (auto& x : v) x = static_cast<double>(static_cast<float>(x));
    w[name] = v;
  };
  formats::for_each_tensor(cfg, [&](std::uint32_t, const formats::TensorSpec& s) {
    std::vector<std::int64_t> shape(s.shape, s.shape + s.ndim);
    fill(s.name, shape);
  });
  if (extras)
    for (const char* n : {"critic.w1", "critic.b1", "critic.w2", "critic.b2", "actor.log_std", "pred.w1",
                          "pred.b1", "pred.w2", "pred.b2"})
      fill(n, extra_shape(cfg, n));
  return w;
}

std::vector<StepInput> random_episode(const ModelConfig& cfg, std::uint32_t steps, std::uint32_t n_present,
                                      std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.5);
  std::uniform_real_distribution<double> ua(-1.0, 1.0);
  std::vector<StepInput> ep;
  for (std::uint32_t t = 0; t < steps; ++t) {
    StepInput s(n_agents(cfg));
    for (std::uint32_t k = 0; k < s.size(); ++k) {
      AgentInput& a = s[k];
      a.exists = k == 0 || k <= n_present;
      a.obs.assign(cfg.obs_dim, 0.0);
      a.prev_action.assign(cfg.act_dim, 0.0);
      if (!a.exists) continue;
      for (auto& v : a.obs) v = static_cast<float>(nd(rng));
      for (int i = 0; i < 3; ++i) {
        a.rel_pos[i] = k == 0 ? 0.0 : static_cast<float>(nd(rng));
        a.rel_vel[i] = k == 0 ? 0.0 : static_cast<float>(nd(rng));
      }
      if (t > 0)
        for (auto& v : a.prev_action) v = static_cast<float>(ua(rng));
      a.prev_reward = t > 0 ? static_cast<float>(ua(rng)) : 0.0;
    }
    ep.push_back(std::move(s));
  }
  return ep;
}

}  // namespace dtppo::reference
