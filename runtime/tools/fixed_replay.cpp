// fixed_replay BLOB INPUTS: runs a fixed-point blob over recorded Q16.16
// inputs through dtppo_rt_step_q16 and prints the actions (4 integers a line).
// Built for the host and for aarch64 (run under qemu-aarch64) so a test can
// check the integer path is bit-identical across targets.
// INPUTS: int32 little-endian words; per step: reset flag, number of agents
// present (>= 1), then per agent obs[obs_dim], rel_pos[3], rel_vel[3],
// prev_action[4], prev_reward.
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "dtppo/dtppo_rt.h"

namespace {
std::vector<unsigned char> slurp(const char* path) {
  std::vector<unsigned char> b;
  FILE* f = std::fopen(path, "rb");
  if (f == nullptr) return b;
  unsigned char buf[65536];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) b.insert(b.end(), buf, buf + n);
  std::fclose(f);
  return b;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: fixed_replay BLOB INPUTS\n");
    return 2;
  }
  const std::vector<unsigned char> raw = slurp(argv[1]);
  std::vector<unsigned long long> aligned((raw.size() + 7) / 8 + 2);
  auto* blob = reinterpret_cast<unsigned char*>(aligned.data());
  if ((reinterpret_cast<unsigned long>(blob) & 15u) != 0) blob += 8;
  for (size_t i = 0; i < raw.size(); ++i) blob[i] = raw[i];
  size_t need = 0;
  if (dtppo_rt_arena_size(blob, raw.size(), &need) != DTPPO_RT_OK) {
    std::fprintf(stderr, "fixed_replay: bad blob\n");
    return 1;
  }
  std::vector<unsigned long long> arena(need / 8 + 4);
  auto* ar = reinterpret_cast<unsigned char*>(arena.data());
  if ((reinterpret_cast<unsigned long>(ar) & 15u) != 0) ar += 8;
  dtppo_rt_ctx ctx;
  // the bundle this replay feeds is the blob's own (read back from the header)
  const dtppo_model_config* cfg = nullptr;
  dtppo_rt_feed feed{1, 0, 0, 0};
  {
    const auto u32 = [&](size_t off) {
      return static_cast<uint32_t>(blob[off]) | (static_cast<uint32_t>(blob[off + 1]) << 8) |
             (static_cast<uint32_t>(blob[off + 2]) << 16) | (static_cast<uint32_t>(blob[off + 3]) << 24);
    };
    feed = dtppo_rt_feed{u32(100), u32(40), u32(48), u32(104)};
  }
  int rc = dtppo_rt_init(&ctx, blob, raw.size(), ar, need, &feed);
  if (rc != DTPPO_RT_OK || dtppo_rt_is_fixed(&ctx) != 1) {
    std::fprintf(stderr, "fixed_replay: init: %s\n", dtppo_rt_strerror(rc));
    return 1;
  }
  cfg = dtppo_rt_config(&ctx);
  const std::vector<unsigned char> in = slurp(argv[2]);
  std::vector<int32_t> w(in.size() / 4);
  for (size_t i = 0; i < w.size(); ++i)
    w[i] = static_cast<int32_t>(
        static_cast<uint32_t>(in[4 * i]) | (static_cast<uint32_t>(in[4 * i + 1]) << 8) |
        (static_cast<uint32_t>(in[4 * i + 2]) << 16) | (static_cast<uint32_t>(in[4 * i + 3]) << 24));
  size_t p = 0;
  const uint32_t od = cfg->obs_dim;
  std::vector<dtppo_rt_agent_q16> ag(cfg->n_neighbors + 1);
  while (p + 2 <= w.size()) {
    if (w[p] != 0) dtppo_rt_reset(&ctx);
    const uint32_t n = static_cast<uint32_t>(w[p + 1]);
    p += 2;
    if (n == 0 || n > ag.size() || p + n * (od + 11) > w.size()) return 1;
    for (uint32_t k = 0; k < n; ++k) {
      ag[k].obs = &w[p];
      p += od;
      for (int i = 0; i < 3; ++i) ag[k].rel_pos[i] = w[p++];
      for (int i = 0; i < 3; ++i) ag[k].rel_vel[i] = w[p++];
      for (int i = 0; i < 4; ++i) ag[k].prev_action[i] = w[p++];
      ag[k].prev_reward = w[p++];
    }
    int32_t a[4];
    rc = dtppo_rt_step_q16(&ctx, &ag[0], n > 1 ? &ag[1] : nullptr, n - 1, a);
    if (rc != DTPPO_RT_OK) return 1;
    std::printf("%d %d %d %d\n", static_cast<int>(a[0]), static_cast<int>(a[1]), static_cast<int>(a[2]),
                static_cast<int>(a[3]));
  }
  return 0;
}
