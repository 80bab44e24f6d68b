// The C API of dtppo_rt.h over the C++ core.
#include <new>

#include "core.h"
#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/tensors.h"

namespace {

using dtppo::rt::Core;

constexpr uint64_t kLive = 0x4454505052543031ull;  // "DTPPRT01"

struct CtxImpl {
  uint64_t live;
  Core* core;
  uint64_t required;
  int32_t blob_error;
  int32_t pad;
};
static_assert(sizeof(CtxImpl) <= sizeof(dtppo_rt_ctx), "dtppo_rt_ctx too small");

CtxImpl* impl(dtppo_rt_ctx* c) {
  return reinterpret_cast<CtxImpl*>(c->opaque);
}
const CtxImpl* impl(const dtppo_rt_ctx* c) {
  return reinterpret_cast<const CtxImpl*>(c->opaque);
}

bool finite(float f) {
  uint32_t u;
  __builtin_memcpy(&u, &f, 4);
  return (u & 0x7F800000u) != 0x7F800000u;
}

bool agent_finite(const dtppo_rt_agent& a, uint32_t obs_dim) {
  if (a.obs == nullptr) return false;
  bool ok = finite(a.prev_reward);
  for (uint32_t i = 0; i < obs_dim; ++i) ok = ok && finite(a.obs[i]);
  for (int i = 0; i < 3; ++i) ok = ok && finite(a.rel_pos[i]) && finite(a.rel_vel[i]);
  for (uint32_t i = 0; i < DTPPO_RT_ACT_DIM; ++i) ok = ok && finite(a.prev_action[i]);
  return ok;
}

void safe_action(float* action) {
  if (action != nullptr)
    for (uint32_t i = 0; i < DTPPO_RT_ACT_DIM; ++i) action[i] = 0.0f;
}

}  // namespace

extern "C" {

int dtppo_rt_init(dtppo_rt_ctx* ctx, const void* blob, size_t blob_len, void* arena, size_t arena_len,
                  const dtppo_rt_feed* feed) {
  if (ctx == nullptr) return DTPPO_RT_E_NULL;
  CtxImpl* c = impl(ctx);
  *c = CtxImpl{0, nullptr, 0, 0, 0};
  if (blob == nullptr || feed == nullptr) return DTPPO_RT_E_NULL;
  dtppo::formats::BlobView view;
  c->blob_error = view.open(blob, blob_len);
  if (c->blob_error != DTPPO_FMT_OK) return DTPPO_RT_E_BLOB;
  const dtppo_model_config& m = view.config();
  if (m.act_dim != DTPPO_RT_ACT_DIM) return DTPPO_RT_E_UNSUPPORTED;
  c->required = dtppo::rt::arena_bytes(m);
  if (view.arena_bytes() < c->required) return DTPPO_RT_E_ARENA_MISMATCH;
  const auto& b = view.bundle();
  if (feed->obs_layout_version != b.obs_layout_version || feed->obs_dim != m.obs_dim ||
      feed->max_neighbors > m.n_neighbors || feed->decision_mhz != b.decision_mhz)
    return DTPPO_RT_E_BUNDLE_MISMATCH;
  if (arena == nullptr) return DTPPO_RT_E_NULL;
  if ((reinterpret_cast<uintptr_t>(arena) & (DTPPO_RT_ARENA_ALIGN - 1u)) != 0u) return DTPPO_RT_E_ARENA_ALIGN;
  if (arena_len < c->required) return DTPPO_RT_E_ARENA_SMALL;
  auto* base = static_cast<uint8_t*>(arena);
  Core* core = new (base) Core{};
  core->cfg = m;
  core->bundle = b;
  dtppo::rt::layout(core, m, base);
  if (!dtppo::rt::bind(core, view)) return DTPPO_RT_E_BLOB;
  dtppo::rt::reset(core);
  c->core = core;
  c->live = kLive;
  return DTPPO_RT_OK;
}

int dtppo_rt_reset(dtppo_rt_ctx* ctx) {
  if (ctx == nullptr) return DTPPO_RT_E_NULL;
  CtxImpl* c = impl(ctx);
  if (c->live != kLive) return DTPPO_RT_E_NOT_INIT;
  dtppo::rt::reset(c->core);
  return DTPPO_RT_OK;
}

int dtppo_rt_step(dtppo_rt_ctx* ctx, const dtppo_rt_agent* self, const dtppo_rt_agent* neighbors,
                  uint32_t n_neighbors, float action[DTPPO_RT_ACT_DIM]) {
  safe_action(action);
  if (ctx == nullptr || self == nullptr || action == nullptr) return DTPPO_RT_E_NULL;
  CtxImpl* c = impl(ctx);
  if (c->live != kLive) return DTPPO_RT_E_NOT_INIT;
  Core* core = c->core;
  if (n_neighbors > core->cfg.n_neighbors) return DTPPO_RT_E_NEIGHBORS;
  if (n_neighbors > 0 && neighbors == nullptr) return DTPPO_RT_E_NULL;
  bool has_obs = self->obs != nullptr;
  for (uint32_t k = 0; k < n_neighbors; ++k) has_obs = has_obs && neighbors[k].obs != nullptr;
  if (!has_obs) return DTPPO_RT_E_NULL;
  bool ok = agent_finite(*self, core->cfg.obs_dim);
  for (uint32_t k = 0; k < n_neighbors; ++k) ok = ok && agent_finite(neighbors[k], core->cfg.obs_dim);
  if (!ok) return DTPPO_RT_E_NONFINITE;
  float out[DTPPO_RT_ACT_DIM];
  dtppo::rt::step(core, self, neighbors, n_neighbors, out);
  for (uint32_t i = 0; i < DTPPO_RT_ACT_DIM; ++i) action[i] = out[i];
  return DTPPO_RT_OK;
}

int dtppo_rt_velocity(const dtppo_rt_ctx* ctx, const float action[DTPPO_RT_ACT_DIM], float velocity[3]) {
  if (velocity != nullptr) velocity[0] = velocity[1] = velocity[2] = 0.0f;
  if (ctx == nullptr || action == nullptr || velocity == nullptr) return DTPPO_RT_E_NULL;
  const CtxImpl* c = impl(ctx);
  if (c->live != kLive) return DTPPO_RT_E_NOT_INIT;
  const float n2 = action[0] * action[0] + action[1] * action[1] + action[2] * action[2];
  if (!(n2 > 0.0f) || !finite(n2)) return finite(n2) ? DTPPO_RT_OK : DTPPO_RT_E_NONFINITE;
  const float mag = action[3] < 0.0f ? -action[3] : action[3];
  const float k = c->core->bundle.speed_limit * mag / __builtin_sqrtf(n2);
  for (int i = 0; i < 3; ++i) velocity[i] = k * action[i];
  return DTPPO_RT_OK;
}

int dtppo_rt_arena_size(const void* blob, size_t blob_len, size_t* bytes) {
  if (bytes == nullptr) return DTPPO_RT_E_NULL;
  *bytes = 0;
  dtppo::formats::BlobView view;
  if (view.open(blob, blob_len) != DTPPO_FMT_OK) return DTPPO_RT_E_BLOB;
  *bytes = dtppo::rt::arena_bytes(view.config());
  return DTPPO_RT_OK;
}

size_t dtppo_rt_arena_bytes_for_config(const dtppo_model_config* config) {
  if (config == nullptr || dtppo::formats::validate_config(*config) != DTPPO_FMT_OK) return 0;
  return dtppo::rt::arena_bytes(*config);
}

size_t dtppo_rt_required_arena(const dtppo_rt_ctx* ctx) {
  return ctx == nullptr ? 0 : static_cast<size_t>(impl(ctx)->required);
}
int dtppo_rt_blob_error(const dtppo_rt_ctx* ctx) {
  return ctx == nullptr ? 0 : impl(ctx)->blob_error;
}
uint32_t dtppo_rt_steps(const dtppo_rt_ctx* ctx) {
  return ctx == nullptr || impl(ctx)->live != kLive ? 0u : impl(ctx)->core->steps;
}
const dtppo_model_config* dtppo_rt_config(const dtppo_rt_ctx* ctx) {
  return ctx == nullptr || impl(ctx)->live != kLive ? nullptr : &impl(ctx)->core->cfg;
}

const char* dtppo_rt_strerror(int code) {
  switch (code) {
    case DTPPO_RT_OK: return "ok";
    case DTPPO_RT_E_NULL: return "runtime: a required pointer is null";
    case DTPPO_RT_E_BLOB: return "runtime: the blob failed validation (see dtppo_rt_blob_error)";
    case DTPPO_RT_E_ARENA_SMALL: return "runtime: arena too small (see dtppo_rt_required_arena)";
    case DTPPO_RT_E_ARENA_ALIGN: return "runtime: arena not 16-byte aligned";
    case DTPPO_RT_E_BUNDLE_MISMATCH:
      return "runtime: blob bundle (obs layout, obs_dim, neighbours, decision rate) differs from what is fed";
    case DTPPO_RT_E_UNSUPPORTED: return "runtime: blob valid but not runnable here (act_dim must be 4)";
    case DTPPO_RT_E_NOT_INIT: return "runtime: context not initialised";
    case DTPPO_RT_E_NONFINITE: return "runtime: NaN or Inf in the input (safe action returned)";
    case DTPPO_RT_E_NEIGHBORS: return "runtime: more neighbours than the model has";
    case DTPPO_RT_E_ARENA_MISMATCH: return "runtime: blob states a smaller arena than this runtime needs";
    default: return "runtime: unknown error";
  }
}

unsigned dtppo_rt_abi_version(void) {
  return DTPPO_RT_ABI_VERSION;
}

}  // extern "C"
