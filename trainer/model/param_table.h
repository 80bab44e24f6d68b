// The parameter table: every tensor of the model (names and shapes exactly as docs/MODEL.md) as a named
// view into ONE flat buffer. Gradients and Adam moments use the same layout (same offsets), so an
// optimizer is a loop over one array. Offsets are rounded up to 16 elements (64-byte rows for float);
// the padding stays zero (zero gradient, never updated).
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "model_config.h"

namespace dtppo::trainer {

enum class InitKind { Zero, One, Normal, Orthogonal };

struct ParamEntry {
  std::string name;
  std::vector<std::int64_t> shape;  // row-major, [out, in] for weights
  std::size_t offset = 0;           // into the flat buffer
  std::size_t size = 0;             // product of shape
  InitKind init = InitKind::Zero;
  double init_scale = 0.0;  // gain (orthogonal) or std (normal)
};

class ParamTable {
 public:
  explicit ParamTable(const ModelConfig& cfg);

  const std::vector<ParamEntry>& entries() const { return entries_; }
  std::size_t total() const { return total_; }            // flat buffer length (with padding)
  std::size_t n_values() const;                           // real parameters (without padding)
  const ParamEntry* find(const std::string& name) const;  // nullptr if the variant has no such tensor
  const ParamEntry& at(const std::string& name) const;    // throws std::out_of_range
  std::size_t offset(const std::string& name) const { return at(name).offset; }

 private:
  void add(const std::string& name, std::vector<std::int64_t> shape, InitKind init, double scale);
  // A named view into an allocation made by the caller (the fused QKV groups).
  void add_view(const std::string& name, std::vector<std::int64_t> shape, std::size_t offset,
                std::size_t size, InitKind init, double scale);
  std::vector<ParamEntry> entries_;
  std::map<std::string, std::size_t> index_;
  std::size_t total_ = 0;
};

// CleanRL-style initialisation of a flat buffer (see docs/TRAINER_MODEL.md): orthogonal weights
// (gain sqrt(2) hidden, 0.01 policy output, 1 value output, 1 GRU), zero biases, LayerNorm g=1 b=0,
// embeddings N(0, 0.02^2), log_std 0. Deterministic in the seed (own RNG, no std::distributions).
void init_params(const ParamTable& t, std::uint64_t seed, double* out);
void init_params(const ParamTable& t, std::uint64_t seed, float* out);

}  // namespace dtppo::trainer
