// The fixed-point blob: ranges from the calibration data, int8/int16 weights chosen against the action
// error budget, the per-layer error report.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "convert_internal.h"
#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/primitives.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::formats {

using conv::shape_str;
using conv::spec_shape_str;
using conv::validate_calib;

const char* fx_site_name(std::uint32_t s) {
  static const char* const names[kFxSites] = {
      "input",     "sp.stream", "sp.ln",     "sp.q", "sp.k",      "sp.v",      "sp.hidden", "h",
      "tp.stream", "tp.ln",     "tp.q",      "tp.k", "tp.v",      "tp.hidden", "y",         "mlp.hidden",
      "gru.gates", "z",         "actor.pre", "mu",   "input.act", "input.rew"};
  return s < kFxSites ? names[s] : "?";
}

namespace {

struct Rt {
  AlignedBlob blob;
  std::vector<std::uint8_t> arena;
  dtppo_rt_ctx ctx{};
  explicit Rt(const std::vector<std::uint8_t>& bytes, const ModelConfig& c)
      : blob(aligned_copy(bytes.data(), bytes.size())) {
    size_t need = 0;
    if (dtppo_rt_arena_size(blob.data(), blob.size, &need) != DTPPO_RT_OK)
      throw std::runtime_error("convert: internal error: blob does not validate");
    arena.resize(need + 16);
    auto* a = align_ptr(arena.data(), DTPPO_RT_ARENA_ALIGN);
    BlobView v;
    v.open(blob.data(), blob.size);
    const dtppo_rt_feed feed{v.bundle().obs_layout_version, c.obs_dim, c.n_neighbors,
                             v.bundle().decision_mhz};
    const int rc = dtppo_rt_init(&ctx, blob.data(), blob.size, a, need, &feed);
    if (rc != DTPPO_RT_OK)
      throw std::runtime_error(std::string("convert: runtime init: ") + dtppo_rt_strerror(rc));
  }
};

// Runs every calibration row; calls after(row, action) after each step.
template <class F>
void run_calib(Rt& rt, const CalibData& d, F&& after) {
  const std::uint32_t A = d.agents, od = d.obs_dim;
  std::vector<dtppo_rt_agent> ag(A);
  for (std::uint32_t t = 0; t < d.n; ++t) {
    if (d.episode_start[t] != 0.0f) dtppo_rt_reset(&rt.ctx);
    std::uint32_t present = 0;
    for (std::uint32_t k = 0; k < A; ++k) {
      const std::size_t r = static_cast<std::size_t>(t) * A + k;
      if (d.exists[r] == 0.0f) break;
      dtppo_rt_agent& a = ag[k];
      a.obs = d.obs.data() + r * od;
      for (int i = 0; i < 3; ++i) {
        a.rel_pos[i] = d.rel[r * 6 + i];
        a.rel_vel[i] = d.rel[r * 6 + 3 + i];
      }
      for (int i = 0; i < 4; ++i) a.prev_action[i] = d.prev_action[r * 4 + i];
      a.prev_reward = d.prev_reward[r];
      ++present;
    }
    if (present == 0)
      throw std::runtime_error("calibration: row " + std::to_string(t) + " has no self agent");
    float act[4];
    const int rc = dtppo_rt_step(&rt.ctx, &ag[0], present > 1 ? &ag[1] : nullptr, present - 1, act);
    if (rc != DTPPO_RT_OK)
      throw std::runtime_error("calibration: row " + std::to_string(t) + ": " + dtppo_rt_strerror(rc));
    after(t, act);
  }
}

struct Obs {
  std::uint32_t site, layer;
  std::vector<double> v;
};

void record(void* user, uint32_t site, uint32_t layer, const float* f, const int16_t* q, const int32_t* q32,
            int32_t frac, uint32_t n) {
  auto* out = static_cast<std::vector<Obs>*>(user);
  Obs o{site, layer, std::vector<double>(n)};
  for (uint32_t i = 0; i < n; ++i)
    o.v[i] = f != nullptr   ? f[i]
             : q != nullptr ? std::ldexp(static_cast<double>(q[i]), -frac)
                            : std::ldexp(static_cast<double>(q32[i]), -frac);
  out->push_back(std::move(o));
}

// m 2^-e = s with m in [2^14, 2^15)
void mult_exp(double s, std::int32_t* m, std::int32_t* e) {
  if (!(s > 0)) {
    *m = 16384;
    *e = 61;
    return;
  }
  int ex = static_cast<int>(std::ceil(std::log2(16384.0 / s)));
  double mm = std::round(s * std::ldexp(1.0, ex));
  if (mm >= 32768) {
    --ex;
    mm = std::round(s * std::ldexp(1.0, ex));
  }
  if (ex < 0 || ex > 61)
    throw std::runtime_error("fixed point: a scale out of range (" + std::to_string(s) + ")");
  *m = static_cast<std::int32_t>(mm);
  *e = ex;
}

int frac_for(double maxabs) {
  if (!(maxabs > 0)) return 8;
  const int f = static_cast<int>(std::floor(std::log2(32767.0 / (1.25 * maxabs))));
  return f < 0 ? 0 : (f > 15 ? 15 : f);
}

bool ends_with(const std::string& s, const char* suf) {
  const std::size_t n = std::strlen(suf);
  return s.size() >= n && s.compare(s.size() - n, n, suf) == 0;
}

// Fractional bits of a vector tensor of the fixed blob.
int vector_frac(const std::string& n, const std::int32_t* fr) {
  const bool sp = n.rfind("sp.", 0) == 0, tp = n.rfind("tp.", 0) == 0;
  if (ends_with(n, ".g")) return 16;
  if (sp || tp) {
    const int X = fr[sp ? kFxSpX : kFxTpX], Ln = fr[sp ? kFxSpLn : kFxTpLn];
    if (ends_with(n, tn::kAttnBq)) return fr[sp ? kFxSpQ : kFxTpQ];
    if (ends_with(n, tn::kAttnBk)) return fr[sp ? kFxSpK : kFxTpK];
    if (ends_with(n, tn::kAttnBv)) return fr[sp ? kFxSpV : kFxTpV];
    if (ends_with(n, tn::kMlpB1)) return fr[sp ? kFxSpHid : kFxTpHid];
    if (ends_with(n, tn::kLn1B) || ends_with(n, tn::kLn2B)) return Ln;
    if (n == tn::kSpLnfB) return fr[kFxH];
    if (n == tn::kTpLnfB) return fr[kFxY];
    return X;  // dec, pos, exists, in_*.b, attn.bo, mlp.b2, tp.in.b
  }
  if (n == tn::kNsInB) return fr[kFxH];
  if (n == tn::kMlpEncB1) return fr[kFxMlpHid];
  if (n == tn::kMlpEncB2) return fr[kFxY];
  if (n.rfind("gru.", 0) == 0) return fr[kFxGru];
  if (n == tn::kResB) return fr[kFxZ];
  if (n == tn::kActorB1) return fr[kFxA1];
  if (n == tn::kActorB2) return fr[kFxMu];
  throw std::runtime_error("fixed point: no site for tensor " + n);
}

// The int32 residual streams: 2 bits of headroom over the calibration range,
// 8..30 fractional bits (8..24 in practice: the streams reach a few units).
int frac_for32(double maxabs) {
  if (!(maxabs > 0)) return 16;
  const int f = static_cast<int>(std::floor(std::log2(2147483647.0 / (4.0 * maxabs))));
  return f < 8 ? 8 : (f > 30 ? 30 : f);
}

struct Quantiser {
  const ModelConfig& cfg;
  const BlobContents& bc;
  std::int32_t fr[kFxSites];

  // The fixed blob with the weight matrices named in w16 in int16, the rest int8.
  std::vector<std::uint8_t> blob(const std::set<std::string>& w16) const {
    BlobContents q;
    q.config = cfg;
    q.bundle = bc.bundle;
    q.fixed = true;
    q.arena_bytes = static_cast<std::uint32_t>(dtppo_rt_arena_bytes_fixed(&cfg));
    for (const char* name : {kShieldParamsName, kShieldRaysName})
      if (const auto it = bc.tensors.find(name); it != bc.tensors.end()) q.tensors[name] = it->second;
    for_each_tensor(cfg, [&](std::uint32_t, const TensorSpec& s) {
      const std::vector<float>& v = bc.tensors.at(s.name);
      const std::uint32_t dt = fixed_dtype(s);
      if (dt == DTPPO_DTYPE_F32) {
        q.tensors[s.name] = v;
      } else if (dt == DTPPO_DTYPE_I8) {
        const bool wide = w16.count(s.name) != 0;
        const double qmax = wide ? 32767.0 : 127.0;
        const std::uint32_t out = s.shape[0], in = s.shape[1];
        std::vector<std::int32_t> wq(v.size());
        std::vector<std::int32_t> rec(2u * out);
        for (std::uint32_t o = 0; o < out; ++o) {
          double mx = 0;
          for (std::uint32_t i = 0; i < in; ++i)
            mx = std::max(mx, std::fabs(static_cast<double>(v[o * in + i])));
          mult_exp(mx / qmax, &rec[2 * o], &rec[2 * o + 1]);
          const double scale = std::ldexp(static_cast<double>(rec[2 * o]), -rec[2 * o + 1]);
          for (std::uint32_t i = 0; i < in; ++i) {
            const double qq = mx > 0 ? std::round(v[o * in + i] / scale) : 0.0;
            wq[o * in + i] = static_cast<std::int32_t>(std::max(-qmax, std::min(qmax, qq)));
          }
        }
        if (wide)
          q.i16[s.name] = std::vector<std::int16_t>(wq.begin(), wq.end());
        else
          q.i8[s.name] = std::vector<std::int8_t>(wq.begin(), wq.end());
        q.scales[s.name] = std::move(rec);
      } else {
        const int f = vector_frac(s.name, fr);
        std::vector<std::int32_t> iv(v.size());
        for (std::size_t i = 0; i < v.size(); ++i) {
          const double x = std::round(std::ldexp(static_cast<double>(v[i]), f));
          if (std::fabs(x) > 2147483647.0)
            throw std::runtime_error(std::string("fixed point: tensor ") + s.name +
                                     " does not fit int32 at its scale");
          iv[i] = static_cast<std::int32_t>(x);
        }
        q.i32[s.name] = std::move(iv);
        q.scales[s.name] = {1, f};
      }
    });
    std::vector<std::int32_t> params(fx_params_len(cfg));
    params[0] = static_cast<std::int32_t>(kFxParamsVersion);
    for (std::uint32_t s = 0; s < kFxSites; ++s) params[1 + s] = fr[s];
    const auto& mean = bc.tensors.at(tn::kNormMean);
    const auto& var = bc.tensors.at(tn::kNormVar);
    for (std::uint32_t i = 0; i < feat_dim(cfg); ++i) {
      const double m = std::round(static_cast<double>(mean[i]) * 65536.0);
      if (std::fabs(m) > 2147483647.0) throw std::runtime_error("fixed point: norm.mean beyond Q16.16");
      params[1 + kFxSites + 3 * i] = static_cast<std::int32_t>(m);
      mult_exp(1.0 / std::sqrt(static_cast<double>(var[i]) + 1e-8), &params[1 + kFxSites + 3 * i + 1],
               &params[1 + kFxSites + 3 * i + 2]);
    }
    q.i32[kFxParamsName] = std::move(params);
    return write_blob(q);
  }
};

// Actions of a blob over the calibration inputs.
std::vector<std::array<float, 4>> calib_actions(const std::vector<std::uint8_t>& blob, const ModelConfig& cfg,
                                                const CalibData& calib) {
  Rt rt(blob, cfg);
  std::vector<std::array<float, 4>> acts;
  acts.reserve(calib.n);
  run_calib(rt, calib, [&](std::uint32_t, const float* a) { acts.push_back({a[0], a[1], a[2], a[3]}); });
  return acts;
}

std::pair<double, double> action_error(const std::vector<std::array<float, 4>>& a,
                                       const std::vector<std::array<float, 4>>& b) {
  double mx = 0, sum = 0;
  for (std::size_t t = 0; t < a.size(); ++t)
    for (int i = 0; i < 4; ++i) {
      const double e = std::fabs(static_cast<double>(a[t][i]) - b[t][i]);
      mx = std::max(mx, e);
      sum += e;
    }
  return {mx, a.empty() ? 0.0 : sum / (4.0 * static_cast<double>(a.size()))};
}

// float32 blob with one weight matrix replaced by its int8 rounding (per-row
// symmetric, as the fixed blob stores it): how much that tensor's int8
// rounding alone moves the actions.
std::vector<std::uint8_t> with_int8_rounding(const BlobContents& bc, const TensorSpec& s) {
  BlobContents c = bc;
  auto& v = c.tensors.at(s.name);
  const std::uint32_t out = s.shape[0], in = s.shape[1];
  for (std::uint32_t o = 0; o < out; ++o) {
    double mx = 0;
    for (std::uint32_t i = 0; i < in; ++i) mx = std::max(mx, std::fabs(static_cast<double>(v[o * in + i])));
    if (!(mx > 0)) continue;
    std::int32_t m = 0, e = 0;
    mult_exp(mx / 127.0, &m, &e);
    const double scale = std::ldexp(static_cast<double>(m), -e);
    for (std::uint32_t i = 0; i < in; ++i)
      v[o * in + i] =
          static_cast<float>(std::max(-127.0, std::min(127.0, std::round(v[o * in + i] / scale))) * scale);
  }
  return write_blob(c);
}

}  // namespace

namespace conv {

ConvertResult convert_fixed(const ConvertResult& f32, const BlobContents& bc, const CalibData& calib,
                            const ConvertOptions& opt) {
  const ModelConfig& cfg = f32.config;
  if (calib.agents != n_agents(cfg) || calib.obs_dim != cfg.obs_dim)
    throw std::runtime_error("calibration data: agents/obs_dim do not match the model");
  if (calib.obs.size() != static_cast<std::size_t>(calib.n) * calib.agents * calib.obs_dim)
    throw std::runtime_error("calibration data: obs does not hold n x agents x obs_dim values");
  validate_calib(calib);
  // 1. ranges of every activation site on the float32 runtime
  std::vector<double> maxabs(kFxSites, 0.0);
  {
    Rt rt(f32.blob, cfg);
    std::vector<Obs> seen;
    dtppo_rt_set_observer(&rt.ctx, record, &seen);
    run_calib(rt, calib, [&](std::uint32_t, const float*) {
      for (const auto& o : seen)
        for (double v : o.v) maxabs[o.site] = std::max(maxabs[o.site], std::fabs(v));
      seen.clear();
    });
  }
  Quantiser qz{cfg, bc, {}};
  for (std::uint32_t s = 0; s < kFxSites; ++s)
    qz.fr[s] = fx_site_is_stream(s) ? frac_for32(maxabs[s]) : frac_for(maxabs[s]);
  qz.fr[kFxIn] = 11;  // inputs are clipped to [-10, 10]
  // previous actions and rewards have their own scales (the low-variance
  // action and reward tokens feed LayerNorms: their rounding is amplified by
  // 1/sd there): actions are in [-1, 1]; rewards at least +-2 of range
  double act_max = 1.0, rew_max = 2.0;
  for (float v : calib.prev_action) act_max = std::max(act_max, std::fabs(static_cast<double>(v)));
  for (float v : calib.prev_reward) rew_max = std::max(rew_max, std::fabs(static_cast<double>(v)));
  qz.fr[kFxInA] = frac_for(act_max);
  qz.fr[kFxInR] = frac_for(rew_max);
  // 2. weight precision: int8, int16, or (auto) int8 unless the calibration
  // error exceeds the budget, then int16 for the tensors whose int8 rounding
  // moves the actions most (1, 2, 4, ... of them) until it does not
  std::vector<std::string> weights;
  for_each_tensor(cfg, [&](std::uint32_t, const TensorSpec& s) {
    if (fixed_dtype(s) == DTPPO_DTYPE_I8) weights.push_back(s.name);
  });
  const auto ref_acts = calib_actions(f32.blob, cfg, calib);
  std::set<std::string> w16;
  std::vector<std::uint8_t> blob;
  std::vector<std::pair<double, std::string>> sens;
  if (opt.weights == "i16") {
    w16.insert(weights.begin(), weights.end());
    blob = qz.blob(w16);
  } else {
    blob = qz.blob(w16);
    if (opt.weights == "auto" &&
        action_error(calib_actions(blob, cfg, calib), ref_acts).first > opt.weight_budget) {
      for_each_tensor(cfg, [&](std::uint32_t, const TensorSpec& s) {
        if (fixed_dtype(s) != DTPPO_DTYPE_I8) return;
        const auto e = action_error(calib_actions(with_int8_rounding(bc, s), cfg, calib), ref_acts).first;
        sens.push_back({e, s.name});
      });
      std::stable_sort(sens.begin(), sens.end(),
                       [](const auto& a, const auto& b) { return a.first > b.first; });
      for (std::size_t k = 1;; k = std::min(sens.size(), 2 * k)) {
        w16.clear();
        for (std::size_t i = 0; i < k; ++i) w16.insert(sens[i].second);
        blob = qz.blob(w16);
        if (k == sens.size() ||
            action_error(calib_actions(blob, cfg, calib), ref_acts).first <= opt.weight_budget)
          break;
      }
    }
  }
  ConvertResult r;
  r.config = cfg;
  r.bundle = f32.bundle;
  r.blob = std::move(blob);
  r.int16_weights.assign(w16.begin(), w16.end());
  // 3. per-layer error report: both runtimes over the calibration inputs
  Rt a(f32.blob, cfg), b(r.blob, cfg);
  std::vector<Obs> fa, fb;
  dtppo_rt_set_observer(&a.ctx, record, &fa);
  dtppo_rt_set_observer(&b.ctx, record, &fb);
  std::vector<std::vector<Obs>> fa_steps;
  run_calib(a, calib, [&](std::uint32_t, const float*) {
    fa_steps.push_back(std::move(fa));
    fa.clear();
  });
  std::map<std::pair<std::uint32_t, std::uint32_t>, LayerError> table;
  std::vector<std::array<float, 4>> acts;
  bool aligned = true;
  run_calib(b, calib, [&](std::uint32_t t, const float* act) {
    acts.push_back({act[0], act[1], act[2], act[3]});
    const std::vector<Obs>& ref = fa_steps[t];
    if (ref.size() != fb.size()) aligned = false;
    for (std::size_t idx = 0; aligned && idx < fb.size(); ++idx) {
      const Obs& o = fb[idx];
      if (ref[idx].site != o.site || ref[idx].layer != o.layer || ref[idx].v.size() != o.v.size()) {
        aligned = false;
        break;
      }
      LayerError& le = table[{o.site, o.layer}];
      le.site = fx_site_name(o.site);
      le.layer = o.layer;
      le.frac = qz.fr[o.site];
      for (std::size_t i = 0; i < o.v.size(); ++i) {
        const double e = std::fabs(o.v[i] - ref[idx].v[i]);
        le.max_err = std::max(le.max_err, e);
        le.mean_err += e;
        le.max_abs_ref = std::max(le.max_abs_ref, std::fabs(ref[idx].v[i]));
        ++le.count;
      }
    }
    fb.clear();
  });
  if (!aligned)
    throw std::runtime_error("convert: internal error: float and fixed observations differ in order");
  const auto [amax, amean] = action_error(acts, ref_acts);
  std::ostringstream rep;
  rep << "fixed point vs float32 on " << calib.n << " calibration decisions (streams int32, " << w16.size()
      << " of " << weights.size() << " weight matrices int16";
  if (!sens.empty()) rep << ", chosen by their int8 rounding's action error; budget " << opt.weight_budget;
  rep << ")\n";
  char line[200];
  std::snprintf(line, sizeof line, "  %-12s %5s %4s %12s %12s %12s\n", "site", "layer", "frac", "max|f32|",
                "max err", "mean err");
  rep << line;
  for (auto& [key, le] : table) {
    if (le.count != 0) le.mean_err /= static_cast<double>(le.count);
    std::snprintf(line, sizeof line, "  %-12s %5u %4d %12.4g %12.4g %12.4g\n", le.site.c_str(), le.layer,
                  le.frac, le.max_abs_ref, le.max_err, le.mean_err);
    rep << line;
    r.layers.push_back(le);
  }
  r.action_max_err = amax;
  r.action_mean_err = amean;
  // The blob must meet its stated budget and have finite statistics, unless the caller accepts it.
  bool finite = std::isfinite(amax) && std::isfinite(amean);
  for (const auto& le : r.layers)
    finite =
        finite && std::isfinite(le.max_err) && std::isfinite(le.mean_err) && std::isfinite(le.max_abs_ref);
  if (!finite && !opt.allow_over_budget)
    throw std::runtime_error(
        "fixed point: the measured errors are not finite (no blob written; "
        "--allow-over-budget writes it anyway)");
  if (amax > opt.weight_budget && !opt.allow_over_budget) {
    char msg[240];
    std::snprintf(
        msg, sizeof msg,
        "fixed point: the measured max action error %.4g exceeds the budget %.4g (weights %s; no blob "
        "written; --weights i16, a larger --budget or --allow-over-budget)",
        amax, opt.weight_budget, opt.weights.c_str());
    throw std::runtime_error(msg);
  }
  std::snprintf(line, sizeof line, "  %-12s %5s %4s %12s %12.4g %12.4g\n", "action", "", "", "", amax, amean);
  rep << line;
  if (!w16.empty()) {
    rep << "  int16 weights:";
    for (const auto& n : w16) rep << " " << n;
    rep << "\n";
  }
  r.report = rep.str();
  return r;
}

}  // namespace conv

}  // namespace dtppo::formats
