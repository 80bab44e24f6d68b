#include "param_table.h"

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <stdexcept>

namespace dtppo::trainer {

namespace {
constexpr double kSqrt2 = 1.4142135623730951;
constexpr double kEmbStd = 0.02;
}  // namespace

void ParamTable::add(const std::string& name, std::vector<std::int64_t> shape, InitKind init, double scale) {
  ParamEntry e;
  e.name = name;
  e.shape = std::move(shape);
  e.size = 1;
  for (auto s : e.shape) e.size *= static_cast<std::size_t>(s);
  e.offset = total_;
  e.init = init;
  e.init_scale = scale;
  total_ += (e.size + 15) / 16 * 16;
  index_[name] = entries_.size();
  entries_.push_back(std::move(e));
}

// Pre-LN block. wq, wk, wv are adjacent (and bq, bk, bv), so the model runs one fused QKV GEMM.
void ParamTable::add_block(const std::string& p, int w, const ModelConfig& c) {
  const std::int64_t in = c.inner(), hid = static_cast<std::int64_t>(c.mlp_ratio) * w;
  add(p + "ln1.g", {w}, InitKind::One, 0);
  add(p + "ln1.b", {w}, InitKind::Zero, 0);
  // wq, wk, wv (and bq, bk, bv) share one padded allocation, registered as three named sub-views,
  // so the fused QKV weight [3*inner, w] and bias [3*inner] are contiguous.
  const std::size_t qkv_off = total_;
  const std::size_t wsz = static_cast<std::size_t>(in) * w;
  const char* wn[3] = {"attn.wq", "attn.wk", "attn.wv"};
  for (int i = 0; i < 3; ++i) {
    ParamEntry e;
    e.name = p + wn[i];
    e.shape = {in, w};
    e.size = wsz;
    e.offset = qkv_off + i * wsz;
    e.init = InitKind::Orthogonal;
    e.init_scale = kSqrt2;
    index_[e.name] = entries_.size();
    entries_.push_back(e);
  }
  total_ += (3 * wsz + 15) / 16 * 16;
  const std::size_t b_off = total_;
  const char* bn[3] = {"attn.bq", "attn.bk", "attn.bv"};
  for (int i = 0; i < 3; ++i) {
    ParamEntry e;
    e.name = p + bn[i];
    e.shape = {in};
    e.size = static_cast<std::size_t>(in);
    e.offset = b_off + i * e.size;
    e.init = InitKind::Zero;
    index_[e.name] = entries_.size();
    entries_.push_back(e);
  }
  total_ += (3 * static_cast<std::size_t>(in) + 15) / 16 * 16;
  add(p + "attn.wo", {w, in}, InitKind::Orthogonal, kSqrt2);
  add(p + "attn.bo", {w}, InitKind::Zero, 0);
  add(p + "ln2.g", {w}, InitKind::One, 0);
  add(p + "ln2.b", {w}, InitKind::Zero, 0);
  add(p + "mlp.w1", {hid, w}, InitKind::Orthogonal, kSqrt2);
  add(p + "mlp.b1", {hid}, InitKind::Zero, 0);
  add(p + "mlp.w2", {w, hid}, InitKind::Orthogonal, kSqrt2);
  add(p + "mlp.b2", {w}, InitKind::Zero, 0);
}

ParamTable::ParamTable(const ModelConfig& c) {
  c.validate();
  const int d = c.d_model, dt = c.d_temporal, hh = c.head_hidden;
  const auto O = InitKind::Orthogonal;
  const auto Z = InitKind::Zero;
  if (c.has_spatial()) {
    add("sp.dec", {d}, InitKind::Normal, kEmbStd);
    add("sp.in_o.w", {d, c.feat_dim()}, O, kSqrt2);
    add("sp.in_o.b", {d}, Z, 0);
    add("sp.in_a.w", {d, c.act_dim}, O, kSqrt2);
    add("sp.in_a.b", {d}, Z, 0);
    add("sp.in_r.w", {d, 1}, O, kSqrt2);
    add("sp.in_r.b", {d}, Z, 0);
    add("sp.exists", {2, d}, InitKind::Normal, kEmbStd);
    add("sp.pos", {c.n_tokens(), d}, InitKind::Normal, kEmbStd);
    for (int j = 0; j < c.n_spatial_layers; ++j) add_block("sp.blk" + std::to_string(j) + ".", d, c);
    add("sp.lnf.g", {d}, InitKind::One, 0);
    add("sp.lnf.b", {d}, Z, 0);
  }
  if (c.encoder == Encoder::NoSpatial) {
    add("ns.in.w", {d, c.concat_dim()}, O, kSqrt2);
    add("ns.in.b", {d}, Z, 0);
  }
  if (c.has_temporal_transformer()) {
    add("tp.in.w", {dt, d}, O, kSqrt2);
    add("tp.in.b", {dt}, Z, 0);
    add("tp.pos", {c.window, dt}, InitKind::Normal, kEmbStd);
    for (int j = 0; j < c.n_temporal_layers; ++j) add_block("tp.blk" + std::to_string(j) + ".", dt, c);
    add("tp.lnf.g", {dt}, InitKind::One, 0);
    add("tp.lnf.b", {dt}, Z, 0);
  }
  if (c.encoder == Encoder::GruTemporal) {
    add("gru.w_ih", {3 * dt, d}, O, 1.0);
    add("gru.b_ih", {3 * dt}, Z, 0);
    add("gru.w_hh", {3 * dt, dt}, O, 1.0);
    add("gru.b_hh", {3 * dt}, Z, 0);
  }
  if (c.encoder == Encoder::Mlp) {
    add("mlp_enc.w1", {d, c.concat_dim()}, O, kSqrt2);
    add("mlp_enc.b1", {d}, Z, 0);
    add("mlp_enc.w2", {dt, d}, O, kSqrt2);
    add("mlp_enc.b2", {dt}, Z, 0);
  }
  if (c.residual) {
    add("res.w", {dt, c.obs_dim}, O, kSqrt2);
    add("res.b", {dt}, Z, 0);
  }
  add("actor.w1", {hh, dt}, O, kSqrt2);
  add("actor.b1", {hh}, Z, 0);
  add("actor.w2", {c.act_dim, hh}, O, 0.01);
  add("actor.b2", {c.act_dim}, Z, 0);
  add("actor.log_std", {c.act_dim}, Z, 0);
  add("critic.w1", {hh, dt}, O, kSqrt2);
  add("critic.b1", {hh}, Z, 0);
  add("critic.w2", {1, hh}, O, 1.0);
  add("critic.b2", {1}, Z, 0);
  add("pred.w1", {hh, c.pred_in_dim()}, O, kSqrt2);
  add("pred.b1", {hh}, Z, 0);
  add("pred.w2", {dt, hh}, O, 1.0);
  add("pred.b2", {dt}, Z, 0);
}

std::size_t ParamTable::n_values() const {
  std::size_t n = 0;
  for (const auto& e : entries_) n += e.size;
  return n;
}

const ParamEntry* ParamTable::find(const std::string& name) const {
  auto it = index_.find(name);
  return it == index_.end() ? nullptr : &entries_[it->second];
}

const ParamEntry& ParamTable::at(const std::string& name) const {
  const ParamEntry* e = find(name);
  if (e == nullptr) throw std::out_of_range("model has no tensor '" + name + "'");
  return *e;
}

namespace {

// splitmix64 -> uniform -> Box-Muller: fully specified, identical on every standard library.
struct Rng {
  std::uint64_t s;
  std::uint64_t next() {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() { return (static_cast<double>(next() >> 11) + 0.5) * (1.0 / 9007199254740992.0); }
  double normal() {
    const double u1 = uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
};

// torch.nn.init.orthogonal_: QR of a (rows x cols) normal matrix (transposed when rows < cols),
// Q scaled by sign(diag R).
void orthogonal(Rng& rng, int rows, int cols, double gain, double* out) {
  const bool tr = rows < cols;
  const int r = tr ? cols : rows, c = tr ? rows : cols;
  Eigen::MatrixXd a(r, c);
  for (int i = 0; i < r; ++i)
    for (int j = 0; j < c; ++j) a(i, j) = rng.normal();
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(a);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(r, c);
  Eigen::MatrixXd rr = qr.matrixQR().topRows(c).triangularView<Eigen::Upper>();
  for (int j = 0; j < c; ++j)
    if (rr(j, j) < 0) q.col(j) *= -1.0;
  if (tr) q.transposeInPlace();
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < cols; ++j) out[static_cast<std::size_t>(i) * cols + j] = gain * q(i, j);
}

}  // namespace

void init_params(const ParamTable& t, std::uint64_t seed, double* out) {
  for (std::size_t i = 0; i < t.total(); ++i) out[i] = 0.0;
  Rng rng{seed * 0x2545F4914F6CDD1Dull + 0x1234567ull};
  for (const auto& e : t.entries()) {
    double* p = out + e.offset;
    switch (e.init) {
      case InitKind::Zero: break;
      case InitKind::One:
        for (std::size_t i = 0; i < e.size; ++i) p[i] = 1.0;
        break;
      case InitKind::Normal:
        for (std::size_t i = 0; i < e.size; ++i) p[i] = e.init_scale * rng.normal();
        break;
      case InitKind::Orthogonal: {
        const int rows = static_cast<int>(e.shape[0]);
        const int cols = e.shape.size() > 1 ? static_cast<int>(e.shape[1]) : 1;
        orthogonal(rng, rows, cols, e.init_scale, p);
        break;
      }
    }
  }
}

void init_params(const ParamTable& t, std::uint64_t seed, float* out) {
  std::vector<double> tmp(t.total());
  init_params(t, seed, tmp.data());
  for (std::size_t i = 0; i < t.total(); ++i) out[i] = static_cast<float>(tmp[i]);
}

}  // namespace dtppo::trainer
