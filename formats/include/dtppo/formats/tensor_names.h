// The names of the model's tensors (docs/MODEL.md), spelled once: the blob's tensor table
// (tensors.h), the trainer's parameter table and the runtime's weight binding all use these.
// A block tensor is <stack>blk<j>.<suffix>, e.g. "sp.blk0.attn.wq".
#pragma once

namespace dtppo::formats::tn {

inline constexpr char kNormMean[] = "norm.mean";
inline constexpr char kNormVar[] = "norm.var";
inline constexpr char kSpDec[] = "sp.dec";
inline constexpr char kSpInOW[] = "sp.in_o.w";
inline constexpr char kSpInOB[] = "sp.in_o.b";
inline constexpr char kSpInAW[] = "sp.in_a.w";
inline constexpr char kSpInAB[] = "sp.in_a.b";
inline constexpr char kSpInRW[] = "sp.in_r.w";
inline constexpr char kSpInRB[] = "sp.in_r.b";
inline constexpr char kSpExists[] = "sp.exists";
inline constexpr char kSpPos[] = "sp.pos";
inline constexpr char kSpLnfG[] = "sp.lnf.g";
inline constexpr char kSpLnfB[] = "sp.lnf.b";
inline constexpr char kNsInW[] = "ns.in.w";
inline constexpr char kNsInB[] = "ns.in.b";
inline constexpr char kMlpEncW1[] = "mlp_enc.w1";
inline constexpr char kMlpEncB1[] = "mlp_enc.b1";
inline constexpr char kMlpEncW2[] = "mlp_enc.w2";
inline constexpr char kMlpEncB2[] = "mlp_enc.b2";
inline constexpr char kTpInW[] = "tp.in.w";
inline constexpr char kTpInB[] = "tp.in.b";
inline constexpr char kTpPos[] = "tp.pos";
inline constexpr char kTpLnfG[] = "tp.lnf.g";
inline constexpr char kTpLnfB[] = "tp.lnf.b";
inline constexpr char kGruWIh[] = "gru.w_ih";
inline constexpr char kGruBIh[] = "gru.b_ih";
inline constexpr char kGruWHh[] = "gru.w_hh";
inline constexpr char kGruBHh[] = "gru.b_hh";
inline constexpr char kResW[] = "res.w";
inline constexpr char kResB[] = "res.b";
inline constexpr char kActorW1[] = "actor.w1";
inline constexpr char kActorB1[] = "actor.b1";
inline constexpr char kActorW2[] = "actor.w2";
inline constexpr char kActorB2[] = "actor.b2";

// Block stacks (prefix of a block's tensors, before the block index) and the tensors of one block.
inline constexpr char kSpBlocks[] = "sp.blk";
inline constexpr char kTpBlocks[] = "tp.blk";
inline constexpr char kLn1G[] = "ln1.g";
inline constexpr char kLn1B[] = "ln1.b";
inline constexpr char kAttnWq[] = "attn.wq";
inline constexpr char kAttnBq[] = "attn.bq";
inline constexpr char kAttnWk[] = "attn.wk";
inline constexpr char kAttnBk[] = "attn.bk";
inline constexpr char kAttnWv[] = "attn.wv";
inline constexpr char kAttnBv[] = "attn.bv";
inline constexpr char kAttnWo[] = "attn.wo";
inline constexpr char kAttnBo[] = "attn.bo";
inline constexpr char kLn2G[] = "ln2.g";
inline constexpr char kLn2B[] = "ln2.b";
inline constexpr char kMlpW1[] = "mlp.w1";
inline constexpr char kMlpB1[] = "mlp.b1";
inline constexpr char kMlpW2[] = "mlp.w2";
inline constexpr char kMlpB2[] = "mlp.b2";

}  // namespace dtppo::formats::tn
