/* The firmware side: the policy blob linked in as a C array (dtppo convert --emit c),
 * a static arena sized by its header, 20 decisions, the actions on the semihosting
 * console. Exit status 0 when every step succeeds. */
#include <dtppo/dtppo_rt.h>
#include <stdint.h>

#include "dtppo_policy.h"
#include "semihost.h"

#define OBS_DIM 91u
#define NEIGHBORS 4u

static _Alignas(16) uint8_t g_arena[DTPPO_POLICY_BLOB_ARENA_BYTES];
static float g_obs[1u + NEIGHBORS][OBS_DIM];

/* "<text><signed number>\n" without printf. */
static void print_num(const char* text, int32_t v) {
  char buf[48];
  char d[12];
  unsigned i = 0, k = 0;
  uint32_t u = v < 0 ? (uint32_t)(-(v + 1)) + 1u : (uint32_t)v;
  while (*text != '\0' && i < 30u) buf[i++] = *text++;
  if (v < 0) buf[i++] = '-';
  do {
    d[k++] = (char)('0' + u % 10u);
    u /= 10u;
  } while (u != 0u);
  while (k != 0u) buf[i++] = d[--k];
  buf[i++] = '\n';
  buf[i] = '\0';
  semihost_write0(buf);
}

int main(void) {
  const dtppo_rt_feed feed = {1u, OBS_DIM, NEIGHBORS, 48000u};
  dtppo_rt_agent agents[1u + NEIGHBORS];
  dtppo_rt_ctx ctx;
  unsigned t, k, i;
  int rc;

  semihost_write0("consumer: dtppo runtime ");
  semihost_write0(dtppo_rt_version_string());
  semihost_write0("\n");
  rc = dtppo_rt_init(&ctx, dtppo_policy_blob, dtppo_policy_blob_len, g_arena, sizeof g_arena, &feed);
  if (rc != DTPPO_RT_OK) {
    semihost_write0("consumer: init: ");
    semihost_write0(dtppo_rt_strerror(rc));
    semihost_write0("\n");
    if (rc == DTPPO_RT_E_BLOB) {
      semihost_write0(dtppo_fmt_strerror(dtppo_rt_blob_error(&ctx)));
      semihost_write0("\n");
    }
    return 1;
  }
  for (t = 0; t < 20u; ++t) {
    float action[DTPPO_RT_ACT_DIM];
    for (k = 0; k <= NEIGHBORS; ++k) {
      for (i = 0; i < OBS_DIM; ++i) g_obs[k][i] = 0.1f * (float)((i * 7u + k * 3u + t) % 17u) - 0.8f;
      agents[k].obs = g_obs[k];
      for (i = 0; i < 3u; ++i) {
        agents[k].rel_pos[i] = k == 0 ? 0.0f : 0.5f * (float)(k + i);
        agents[k].rel_vel[i] = k == 0 ? 0.0f : 0.05f * (float)i;
      }
      for (i = 0; i < DTPPO_RT_ACT_DIM; ++i) agents[k].prev_action[i] = 0.0f;
      agents[k].prev_reward = 0.0f;
    }
    rc = dtppo_rt_step(&ctx, &agents[0], &agents[1], NEIGHBORS, action);
    if (rc != DTPPO_RT_OK) {
      semihost_write0("consumer: step: ");
      semihost_write0(dtppo_rt_strerror(rc));
      semihost_write0("\n");
      return 1;
    }
    if (t + 1u == 20u)
      for (i = 0; i < DTPPO_RT_ACT_DIM; ++i)
        print_num("consumer: action x 1e6 = ", (int32_t)(action[i] * 1e6f));
  }
  print_num("consumer: decisions ok: ", (int32_t)t);
  return 0;
}
