// The C++ core behind dtppo_rt.h: the float32 model of docs/MODEL.md for one
// drone, laid out in the caller's arena. Everything it points to lives either
// in the blob (weights, read in place) or in the arena (state and scratch).
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/blob.h"

namespace dtppo::rt {

using formats::ModelConfig;

struct Block {
  const float *ln1g, *ln1b, *wq, *bq, *wk, *bk, *wv, *bv, *wo, *bo, *ln2g, *ln2b, *w1, *b1, *w2, *b2;
};

struct Core {
  ModelConfig cfg;
  formats::BlobBundle bundle;
  dtppo_rt_observer observe;  // host tooling hook, null in flight
  void* observe_user;
  uint32_t steps;             // decisions since reset (saturates at 2^32-1)
  uint32_t slot;              // ring / KV slot of the next decision (t mod L)
  uint32_t filled;            // valid ring / KV slots: min(t, L)
  uint32_t T, W, hid, inner;  // scratch geometry: max tokens, max width, MLP row stride, heads*head_dim
  float attn_scale;

  // weights (in the blob)
  const float *mean, *var;
  const float *sp_dec, *sp_in_o_w, *sp_in_o_b, *sp_in_a_w, *sp_in_a_b, *sp_in_r_w, *sp_in_r_b, *sp_exists,
      *sp_pos, *sp_lnf_g, *sp_lnf_b;
  const float *ns_w, *ns_b;
  const float *mlp_w1, *mlp_b1, *mlp_w2, *mlp_b2;
  const float *tp_in_w, *tp_in_b, *tp_pos, *tp_lnf_g, *tp_lnf_b;
  const float *gru_w_ih, *gru_b_ih, *gru_w_hh, *gru_b_hh;
  const float *res_w, *res_b;
  const float *act_w1, *act_b1, *act_w2, *act_b2;
  Block* sp_blk;
  Block* tp_blk;

  // state (arena)
  float* inv_std;  // [feat_dim] 1/sqrt(var + 1e-8)
  float* ring;     // [L][ring_w]: W'h+b' (transformer window) or W_ih h + b_ih (gru)
  uint32_t ring_w;
  float* kv;  // causal: [layers][2][L][inner]

  // scratch (arena)
  float* x;                          // [n_agents][feat_dim] normalised inputs
  float *ain, *rin;                  // [n_agents][act_dim], [n_agents]
  uint8_t* ex;                       // [n_agents] exists flags
  float* concat;                     // [concat_dim] (mlp / no_spatial)
  float *X, *Y;                      // [T][W] tokens, LN output
  float *Q, *K, *V, *O;              // [T][inner]
  float* H;                          // [T][hidden]
  float* P;                          // attention scratch (attention_scratch(T, T))
  uint8_t* mask;                     // [T] key may be attended
  float *h, *y, *z, *g, *tmp3, *ah;  // vectors
};

// Arena layout: the Core sits at the start of the arena; computes sizes with base == nullptr, assigns
// the Core's pointers otherwise.
size_t layout(const ModelConfig& cfg, uint8_t* base);
size_t arena_bytes(const ModelConfig& cfg);

// Binds the weights of a validated blob; false if a tensor is missing.
bool bind(Core* core, const formats::BlobView& blob);
void reset(Core* core);
// One decision (inputs already checked finite and n_neighbors in range).
void step(Core* core, const dtppo_rt_agent* self, const dtppo_rt_agent* nb, uint32_t n_nb, float* action);

}  // namespace dtppo::rt
