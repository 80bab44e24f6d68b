/* dtppo_rt: the freestanding Dual-T policy runtime (docs/RUNTIME.md).
 *
 * One context runs one drone's policy: init over a validated blob
 * (formats/SPEC.md, read in place) and a caller-owned arena, then one step per
 * decision. No heap, no exceptions, no RTTI, no global mutable state; every
 * function is reentrant across contexts. */
#ifndef DTPPO_RT_H
#define DTPPO_RT_H

#include <stddef.h>
#include <stdint.h>

#include "dtppo/formats/blob.h"

#ifdef __cplusplus
extern "C" {
#endif

#define DTPPO_RT_ABI_VERSION 3u
/* The package version (the CMake project's; runtime/CMakeLists.txt checks that
 * they agree). Compare with dtppo_rt_version() to catch a header/library mix. */
#define DTPPO_RT_VERSION_MAJOR 0u
#define DTPPO_RT_VERSION_MINOR 1u
#define DTPPO_RT_VERSION_PATCH 0u
#define DTPPO_RT_VERSION_STRING "0.1.0"
#define DTPPO_RT_VERSION \
  (DTPPO_RT_VERSION_MAJOR * 10000u + DTPPO_RT_VERSION_MINOR * 100u + DTPPO_RT_VERSION_PATCH)
/* Blob format versions this runtime reads (formats/SPEC.md; version 2 only as
 * float32). Newer: init fails with DTPPO_RT_E_BLOB and dtppo_rt_blob_error()
 * is DTPPO_FMT_E_VERSION_NEWER. */
#define DTPPO_RT_BLOB_VERSION_MIN 1u
#define DTPPO_RT_BLOB_VERSION_MAX DTPPO_BLOB_VERSION
#define DTPPO_RT_ACT_DIM 4u        /* the runtime serves 4-D velocity actions */
#define DTPPO_RT_MAX_NEIGHBORS 16u /* formats limit; the blob says how many the model has */
#define DTPPO_RT_ARENA_ALIGN 16u

enum dtppo_rt_error {
  DTPPO_RT_OK = 0,
  DTPPO_RT_E_NULL = 1,            /* a required pointer is null */
  DTPPO_RT_E_BLOB = 2,            /* the blob failed validation: dtppo_rt_blob_error() says why */
  DTPPO_RT_E_ARENA_SMALL = 3,     /* arena_len < dtppo_rt_required_arena(ctx) */
  DTPPO_RT_E_ARENA_ALIGN = 4,     /* arena not 16-byte aligned */
  DTPPO_RT_E_BUNDLE_MISMATCH = 5, /* blob bundle disagrees with what the caller feeds */
  DTPPO_RT_E_UNSUPPORTED = 6,     /* valid blob this runtime cannot run (act_dim != 4) */
  DTPPO_RT_E_NOT_INIT = 7,        /* step/reset before a successful init */
  DTPPO_RT_E_NONFINITE = 8,       /* NaN or Inf in the input: safe action returned */
  DTPPO_RT_E_NEIGHBORS = 9,       /* more neighbours than the model has */
  DTPPO_RT_E_ARENA_MISMATCH = 10, /* blob states a smaller arena than this runtime needs */
  DTPPO_RT_ERROR_COUNT = 11
};

/* What the caller feeds; init refuses a blob whose bundle disagrees. */
typedef struct dtppo_rt_feed {
  uint32_t obs_layout_version; /* sim observation layout version (1) */
  uint32_t obs_dim;            /* length of each observation you pass */
  uint32_t max_neighbors;      /* neighbour slots you may pass (<= the model's n_neighbors) */
  uint32_t decision_mhz;       /* your decision rate in millihertz (48 Hz = 48000) */
} dtppo_rt_feed;

/* One agent's inputs for one decision. For the self agent rel_pos/rel_vel are
 * ignored (they are 0 by definition). prev_action is a_{t-1} as executed (in
 * [-1,1]; 0 at the first step), prev_reward r_{t-1} (0 at the first step). */
typedef struct dtppo_rt_agent {
  const float* obs; /* obs_dim raw (unnormalised) values: the agent's own observation */
  float rel_pos[3]; /* p_k - p_self, m, ENU */
  float rel_vel[3]; /* v_k - v_self, m/s, ENU */
  float prev_action[DTPPO_RT_ACT_DIM];
  float prev_reward;
} dtppo_rt_agent;

/* The same inputs in Q16.16 fixed point (value = q / 65536), for FPU-less
 * cores running a fixed-point blob: no float is touched on this path. */
typedef struct dtppo_rt_agent_q16 {
  const int32_t* obs;
  int32_t rel_pos[3];
  int32_t rel_vel[3];
  int32_t prev_action[DTPPO_RT_ACT_DIM];
  int32_t prev_reward;
} dtppo_rt_agent_q16;

/* Host tooling (calibration, per-layer error reports): called for every row
 * of every activation site of a step; f32 (float path), or q (int16) or q32
 * (int32: the residual streams) with `frac` fractional bits (fixed path); the
 * other pointers are null. site: the fx site ids of formats/tensors.h. */
typedef void (*dtppo_rt_observer)(void* user, uint32_t site, uint32_t layer, const float* f32,
                                  const int16_t* q, const int32_t* q32, int32_t frac, uint32_t n);

/* Caller-allocated context; treat as opaque. */
typedef struct dtppo_rt_ctx {
  uint64_t opaque[24];
} dtppo_rt_ctx;

/* Validates `blob` (in place, 16-byte aligned, may be in flash; it must outlive
 * the context), checks it against `feed`, lays the context out in `arena`
 * (16-byte aligned, caller-owned, outlives the context) and resets it.
 * On DTPPO_RT_E_ARENA_SMALL, dtppo_rt_required_arena(ctx) returns the size. */
int dtppo_rt_init(dtppo_rt_ctx* ctx, const void* blob, size_t blob_len, void* arena, size_t arena_len,
                  const dtppo_rt_feed* feed);

/* Forgets the episode (temporal ring / KV cache); call at every episode start. */
int dtppo_rt_reset(dtppo_rt_ctx* ctx);

/* One decision. self: this drone; neighbors: n_neighbors agents nearest first
 * (may be null when n_neighbors == 0); absent slots are padded inside.
 * action: 4 floats, clip(mu, -clip, clip). On any error the action is the
 * safe action (all zeros: zero velocity) and the temporal state is unchanged,
 * except DTPPO_RT_E_NONFINITE for a non-finite *output* (finite inputs that
 * overflow inside a model with absurd weights): safe action, step counted. */
int dtppo_rt_step(dtppo_rt_ctx* ctx, const dtppo_rt_agent* self, const dtppo_rt_agent* neighbors,
                  uint32_t n_neighbors, float action[DTPPO_RT_ACT_DIM]);

/* One decision of a fixed-point blob with integer inputs and outputs
 * (action in Q16.16, clipped to [-1, 1] = [-65536, 65536]). Integer only.
 * A float32 blob returns DTPPO_RT_E_UNSUPPORTED. No NaN can occur. */
int dtppo_rt_step_q16(dtppo_rt_ctx* ctx, const dtppo_rt_agent_q16* self, const dtppo_rt_agent_q16* neighbors,
                      uint32_t n_neighbors, int32_t action[DTPPO_RT_ACT_DIM]);

/* 1 when the context runs a fixed-point blob. */
int dtppo_rt_is_fixed(const dtppo_rt_ctx* ctx);

/* Installs an observer (null to remove); costs one branch per site when unset. */
int dtppo_rt_set_observer(dtppo_rt_ctx* ctx, dtppo_rt_observer fn, void* user);

/* Maps an action to a velocity setpoint with the blob's speed limit and action mapping:
 * VelocityAviary v = speed_limit |a3| a[0:3]/|a[0:3]| (0 when a[0:3] = 0);
 * per-axis v = speed_limit a[0:3] / max(1, |a[0:3]|). */
int dtppo_rt_velocity(const dtppo_rt_ctx* ctx, const float action[DTPPO_RT_ACT_DIM], float velocity[3]);

/* 1 when the blob asks for the range shield (formats/SPEC.md, "Range shield"): the policy was trained
 * behind it and crashes without it, so every action it returns goes through dtppo_rt_shield. */
int dtppo_rt_has_shield(const dtppo_rt_ctx* ctx);

/* The blob's range shield on an action, in place: the velocity it maps to (dtppo_rt_velocity) is
 * limited towards what the drone's range scan and neighbours show, so that it could still stop, and
 * the action becomes the one that flies the filtered velocity. self and neighbors are the inputs of
 * the step that made the action (its range scan, its velocity, the neighbours' rel_pos and rel_vel).
 * A blob without a shield leaves the action unchanged. Float arithmetic only, no allocation; on a
 * non-finite input the action is the safe action (zero velocity) and DTPPO_RT_E_NONFINITE returned. */
int dtppo_rt_shield(const dtppo_rt_ctx* ctx, const dtppo_rt_agent* self, const dtppo_rt_agent* neighbors,
                    uint32_t n_neighbors, float action[DTPPO_RT_ACT_DIM]);

/* Arena bytes a blob needs (validates the blob). */
int dtppo_rt_arena_size(const void* blob, size_t blob_len, size_t* bytes);
/* Arena bytes a model config needs (the converter stores this in the blob);
 * 0 for an invalid config. */
size_t dtppo_rt_arena_bytes_for_config(const dtppo_model_config* config);
/* The same for a fixed-point blob of that config. */
size_t dtppo_rt_arena_bytes_fixed(const dtppo_model_config* config);

size_t dtppo_rt_required_arena(const dtppo_rt_ctx* ctx); /* after init, even a failed one */
int dtppo_rt_blob_error(const dtppo_rt_ctx* ctx);        /* dtppo_fmt_error of the last init */
uint32_t dtppo_rt_steps(const dtppo_rt_ctx* ctx);        /* decisions since reset */
const dtppo_model_config* dtppo_rt_config(const dtppo_rt_ctx* ctx);

const char* dtppo_rt_strerror(int code); /* one line; "unknown error" for unknown codes */
unsigned dtppo_rt_abi_version(void);
/* Version of the linked library: DTPPO_RT_VERSION as it was compiled
 * (major * 10000 + minor * 100 + patch), and as "major.minor.patch". */
uint32_t dtppo_rt_version(void);
const char* dtppo_rt_version_string(void);
/* Oldest and newest blob format versions the linked library reads (either
 * pointer may be null). */
void dtppo_rt_blob_versions(uint32_t* oldest, uint32_t* newest);

#ifdef __cplusplus
}
#endif

#endif
