/* dtppo_consumer BLOB [STEPS]: load a runtime blob (dtppo convert), step it with
 * a synthetic observation and print the actions. Exit status 0 when every step
 * succeeds; otherwise the runtime's error, as a user's program would report it. */
#include <dtppo/dtppo_rt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define OBS_DIM 91u  /* the sim's observation layout 1 (docs/SIM.md) */
#define NEIGHBORS 4u /* up to 4 neighbour slots */
#define DECISION_MHZ 48000u
#define DTPPO_CONSUMER_ALIGN16 _Alignas(16)

static void fill_agent(dtppo_rt_agent* a, float* obs, unsigned k, unsigned t) {
  unsigned i;
  for (i = 0; i < OBS_DIM; ++i) obs[i] = 0.1f * (float)((i * 7u + k * 3u + t) % 17u) - 0.8f;
  memset(a, 0, sizeof *a);
  a->obs = obs;
  for (i = 0; i < 3; ++i) {
    a->rel_pos[i] = k == 0 ? 0.0f : 0.5f * (float)(k + i);
    a->rel_vel[i] = k == 0 ? 0.0f : 0.05f * (float)i;
  }
}

int main(int argc, char** argv) {
  static float obs[1u + NEIGHBORS][OBS_DIM];
  dtppo_rt_agent agents[1u + NEIGHBORS];
  dtppo_rt_ctx ctx;
  const dtppo_rt_feed feed = {1u, OBS_DIM, NEIGHBORS, DECISION_MHZ};
  uint32_t oldest = 0, newest = 0;
  unsigned char* blob;
  void* arena = NULL;
  size_t len, arena_len = 0;
  long size;
  unsigned t, steps = argc > 2 ? (unsigned)strtoul(argv[2], NULL, 10) : 20u;
  int rc;
  FILE* f;

  if (argc < 2) {
    fprintf(stderr, "usage: dtppo_consumer BLOB [STEPS]\n");
    return 2;
  }
  if (dtppo_rt_version() != DTPPO_RT_VERSION) {
    fprintf(stderr, "dtppo_consumer: header %s, library %s\n", DTPPO_RT_VERSION_STRING,
            dtppo_rt_version_string());
    return 2;
  }
  dtppo_rt_blob_versions(&oldest, &newest);
  printf("dtppo runtime %s (ABI %u), blob versions %u..%u\n", dtppo_rt_version_string(),
         dtppo_rt_abi_version(), (unsigned)oldest, (unsigned)newest);

  f = fopen(argv[1], "rb");
  if (f == NULL || fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) <= 0 || fseek(f, 0, SEEK_SET) != 0) {
    fprintf(stderr, "dtppo_consumer: cannot read %s\n", argv[1]);
    return 2;
  }
  len = (size_t)size;
  /* The blob must be 16-byte aligned (DTPPO_BLOB_ALIGN); so must the arena. */
  blob = aligned_alloc(DTPPO_BLOB_ALIGN, (len + 15u) & ~(size_t)15u);
  if (blob == NULL || fread(blob, 1, len, f) != len) {
    fprintf(stderr, "dtppo_consumer: cannot read %s\n", argv[1]);
    return 2;
  }
  fclose(f);

  /* First init with an empty arena validates the blob and the feed and says how much arena it needs. */
  {
    static DTPPO_CONSUMER_ALIGN16 unsigned char probe[16];
    rc = dtppo_rt_init(&ctx, blob, len, probe, 0, &feed);
  }
  if (rc == DTPPO_RT_E_ARENA_SMALL) {
    arena_len = dtppo_rt_required_arena(&ctx);
    arena = aligned_alloc(DTPPO_RT_ARENA_ALIGN, (arena_len + 15u) & ~(size_t)15u);
    rc = arena == NULL ? DTPPO_RT_E_NULL : dtppo_rt_init(&ctx, blob, len, arena, arena_len, &feed);
  }
  if (rc != DTPPO_RT_OK) {
    fprintf(stderr, "dtppo_consumer: %s: %s", argv[1], dtppo_rt_strerror(rc));
    if (rc == DTPPO_RT_E_BLOB) fprintf(stderr, ": %s", dtppo_fmt_strerror(dtppo_rt_blob_error(&ctx)));
    fprintf(stderr, "\n");
    return 1;
  }
  printf("blob %zu bytes, arena %zu bytes, %s\n", len, arena_len,
         dtppo_rt_is_fixed(&ctx) ? "fixed point" : "float32");

  for (t = 0; t < steps; ++t) {
    float action[DTPPO_RT_ACT_DIM];
    unsigned k;
    for (k = 0; k <= NEIGHBORS; ++k) fill_agent(&agents[k], obs[k], k, t);
    rc = dtppo_rt_step(&ctx, &agents[0], &agents[1], NEIGHBORS, action);
    if (rc != DTPPO_RT_OK) {
      fprintf(stderr, "dtppo_consumer: step %u: %s\n", t, dtppo_rt_strerror(rc));
      return 1;
    }
    for (k = 0; k < DTPPO_RT_ACT_DIM; ++k)
      if (!(fabsf(action[k]) <= 1.0f)) {
        fprintf(stderr, "dtppo_consumer: step %u: action out of [-1, 1]\n", t);
        return 1;
      }
    if (t + 1 == steps)
      printf("step %u: action %.6f %.6f %.6f %.6f\n", t, action[0], action[1], action[2], action[3]);
  }
  printf("dtppo_consumer: %u decisions ok\n", steps);
  return 0;
}
