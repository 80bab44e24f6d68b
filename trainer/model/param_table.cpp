#include "param_table.h"

#include <Eigen/Dense>
#include <cmath>
#include <random>
#include <stdexcept>

#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"
#include "random.h"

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
  total_ += formats::align_up(e.size, 16);
  index_[name] = entries_.size();
  entries_.push_back(std::move(e));
}

// The tensors of the blob come from its table (formats/tensors.h: names, shapes, roles), in its order;
// the trainer adds what only training needs (log_std, critic, predictor). Within a block, wq, wk, wv share
// one padded allocation (and bq, bk, bv another), so the fused QKV weight [3*inner, w] and bias [3*inner]
// are contiguous and the model runs one QKV GEMM.
ParamTable::ParamTable(const ModelConfig& c) {
  c.validate();
  const int dt = c.d_temporal, hh = c.head_hidden;
  std::size_t qkv_w = 0, qkv_b = 0;  // the current block's fused allocations
  formats::for_each_tensor(
      formats::config_from_json(c.to_json()), [&](std::uint32_t, const formats::TensorSpec& s) {
        using R = formats::TensorRole;
        if (s.role == R::kNormaliser) return;  // the normaliser is model state, not a parameter
        const std::string name = s.name;
        std::vector<std::int64_t> shape(s.shape, s.shape + s.ndim);
        InitKind init = InitKind::Zero;
        double scale = 0;
        switch (s.role) {
          case R::kWeight:
            init = InitKind::Orthogonal;
            scale = name.compare(0, 4, "gru.") == 0 ? 1.0 : name == formats::tn::kActorW2 ? 0.01 : kSqrt2;
            break;
          case R::kLnGain: init = InitKind::One; break;
          case R::kEmbedding:
            init = InitKind::Normal;
            scale = kEmbStd;
            break;
          default: break;
        }
        const auto ends_with = [&](const char* suffix) {
          const std::size_t n = name.size(), k = std::char_traits<char>::length(suffix);
          return n > k && name[n - k - 1] == '.' && name.compare(n - k, k, suffix) == 0;
        };
        const char* const wn[3] = {formats::tn::kAttnWq, formats::tn::kAttnWk, formats::tn::kAttnWv};
        const char* const bn[3] = {formats::tn::kAttnBq, formats::tn::kAttnBk, formats::tn::kAttnBv};
        for (int i = 0; i < 3; ++i) {
          if (ends_with(wn[i]) || ends_with(bn[i])) {
            const bool weight = ends_with(wn[i]);
            std::size_t size = 1;
            for (auto d : shape) size *= static_cast<std::size_t>(d);
            std::size_t& group = weight ? qkv_w : qkv_b;
            if (i == 0) {  // the group's first member allocates all three
              group = total_;
              total_ += formats::align_up(3 * size, 16);
            }
            add_view(name, std::move(shape), group + static_cast<std::size_t>(i) * size, size, init, scale);
            return;
          }
        }
        add(name, std::move(shape), init, scale);
      });
  add("actor.log_std", {c.act_dim}, InitKind::Zero, 0);
  add("critic.w1", {hh, dt}, InitKind::Orthogonal, kSqrt2);
  add("critic.b1", {hh}, InitKind::Zero, 0);
  add("critic.w2", {1, hh}, InitKind::Orthogonal, 1.0);
  add("critic.b2", {1}, InitKind::Zero, 0);
  add("pred.w1", {hh, c.pred_in_dim()}, InitKind::Orthogonal, kSqrt2);
  add("pred.b1", {hh}, InitKind::Zero, 0);
  add("pred.w2", {dt, hh}, InitKind::Orthogonal, 1.0);
  add("pred.b2", {dt}, InitKind::Zero, 0);
}

void ParamTable::add_view(const std::string& name, std::vector<std::int64_t> shape, std::size_t offset,
                          std::size_t size, InitKind init, double scale) {
  ParamEntry e;
  e.name = name;
  e.shape = std::move(shape);
  e.size = size;
  e.offset = offset;
  e.init = init;
  e.init_scale = scale;
  index_[name] = entries_.size();
  entries_.push_back(std::move(e));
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

struct Rng {
  std::uint64_t s;
  double normal() { return next_normal(s); }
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
