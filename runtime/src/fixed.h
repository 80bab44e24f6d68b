// The fixed-point core: the model of docs/MODEL.md in integers only (int8
// weights, int16 activations, int32/int64 accumulators; see fixed_kernels.h
// for the arithmetic). Mirrors core.h; the same arena discipline.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/blob.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::rt::fx {

using formats::ModelConfig;

struct QLin {
  const int8_t* w;     // int8 weights, or
  const int16_t* w16;  // int16 weights (exactly one is non-null)
  const int32_t* rec;
  const int32_t* b;
  int32_t fb;
};
struct QVec {
  const int32_t* v;
  int32_t f;
};
struct QBlock {
  QVec ln1g, ln1b;
  QLin q, k, v, o;
  QVec ln2g, ln2b;
  QLin w1, w2;
};

struct QCore {
  ModelConfig cfg;
  formats::BlobBundle bundle;
  uint32_t steps, slot, filled;
  uint32_t T, W, hid, inner;
  int32_t fr[formats::kFxSites];
  const int32_t* norm;  // [feat][3]: mean Q16.16, inv m, inv e
  int64_t score_m;
  dtppo_rt_observer observe;
  void* observe_user;

  QVec sp_dec, sp_pos, sp_exists, tp_pos, sp_lnf_g, sp_lnf_b, tp_lnf_g, tp_lnf_b;
  QLin sp_in_o, sp_in_a, sp_in_r, ns, mlp1, mlp2, tp_in, gru_ih, gru_hh, res, act1, act2;
  QBlock* sp_blk;
  QBlock* tp_blk;

  int16_t* ring;    // gru_temporal: the cached W_ih h + b_ih
  int32_t* ring32;  // window mode: the cached temporal input tokens (int32, the stream's scale)
  uint32_t ring_w;
  int16_t* kv;
  int16_t *x, *ain, *rin;
  uint8_t* ex;
  int16_t* concat;
  int32_t* X;  // the residual stream (int32)
  int16_t *Y, *Q, *K, *V, *O, *H;
  int64_t* P;
  uint8_t* mask;
  int16_t *h, *y, *z, *g14, *ah, *tmp3;
  int32_t* g16;
  int32_t* in_q16;  // [n_agents][obs_dim]: the float API's converted observations
};

size_t layout(const ModelConfig& cfg, uint8_t* base);  // bytes; assigns pointers when base != nullptr
bool bind(QCore* c, const formats::BlobView& blob);
void reset(QCore* c);
// Inputs in Q16.16; action out in Q16.16, clipped to [-65536, 65536].
void step(QCore* c, const dtppo_rt_agent_q16* self, const dtppo_rt_agent_q16* nb, uint32_t n_nb,
          int32_t* action);

}  // namespace dtppo::rt::fx
