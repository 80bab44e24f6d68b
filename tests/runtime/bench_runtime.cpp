// bench_runtime: microseconds per decision of the f32 runtime (paper, quick and
// mcu presets; window and causal mode), and the achieved GFLOP/s next to an
// Eigen 149x149 SGEMM measured in the same run (the roofline). One thread.
// FLOP counts are nominal (MODEL.md's way): 2*in*out per linear row and
// 4*T*T*inner per attention, spatial transformer over 16 tokens, temporal over
// L tokens (window) or 1 token against L cached keys (causal). The runtime does
// less than that in window mode (the last layer's queries other than the
// output token are skipped), so its GFLOP/s is an effective rate.
#include <benchmark/benchmark.h>

#include <Eigen/Dense>
#include <ctime>

#include "convert.h"
#include "convert_test_util.h"
#include "rt_test_util.h"

namespace {

using dtppo::formats::ModelConfig;

double block_flops(double T, double keys, double w, double inner, double hidden) {
  return T * (2 * 3 * w * inner + 2 * inner * w + 2 * 2 * w * hidden) + 4 * T * keys * inner;
}

double nominal_flops(const ModelConfig& c) {
  const double d = c.d_model, dt = c.d_temporal, in = dtppo::formats::inner_dim(c), T = 16, L = c.window;
  double f = 0;
  f += 5 * 2 * d * (c.obs_dim + 6) + 5 * 2 * d * 4;
  f += c.n_spatial_layers * block_flops(T, T, d, in, c.mlp_ratio * d);
  if (c.temporal_mode == DTPPO_TEMPORAL_CAUSAL) {
    f += 2 * dt * d + c.n_temporal_layers * block_flops(1, L, dt, in, c.mlp_ratio * dt);
  } else {
    f += L * 2 * dt * d + c.n_temporal_layers * block_flops(L, L, dt, in, c.mlp_ratio * dt);
  }
  f += 2 * dt * c.obs_dim + 2 * c.head_hidden * dt + 2 * 4 * c.head_hidden;
  return f;
}

double g_eigen_gflops = 0;  // measured once in main, before the runtime benchmarks

double measure_eigen() {
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(149, 149), b = Eigen::MatrixXf::Random(149, 149), c(149, 149);
  // thread CPU time, like the benchmarks' own rates (the CI machines are shared)
  auto cpu = [] {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  };
  int n = 0;
  const double t0 = cpu();
  double s = 0;
  while ((s = cpu() - t0) < 0.5) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    ++n;
  }
  return 2.0 * 149 * 149 * 149 * n / s / 1e9;
}

void BM_EigenSgemm149(benchmark::State& st) {
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(149, 149), b = Eigen::MatrixXf::Random(149, 149), c(149, 149);
  for (auto _ : st) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  st.counters["GFLOP/s"] = benchmark::Counter(
      2.0 * 149 * 149 * 149 * static_cast<double>(st.iterations()) / 1e9, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_EigenSgemm149)->Unit(benchmark::kMicrosecond);

// n_present neighbours in every decision (4 = all slots, the worst case; the
// tokens of absent neighbours are skipped by the runtime).
void BM_Runtime(benchmark::State& st, const char* preset, std::uint32_t mode, std::uint32_t n_present = 4) {
  ModelConfig cfg{};
  dtppo::formats::config_preset(preset, &cfg);
  cfg.temporal_mode = mode;
  const auto w = dtppo::reference::random_weights(cfg, 1);
  dtppo::test::Runtime rt(cfg, w);
  if (rt.init_rc != DTPPO_RT_OK) {
    st.SkipWithError(dtppo_rt_strerror(rt.init_rc));
    return;
  }
  const auto ep = dtppo::reference::random_episode(cfg, 64, n_present, 2);
  std::vector<dtppo::test::RtStep> steps;
  for (const auto& s : ep) steps.push_back(dtppo::test::to_rt(s));
  float a[4];
  for (std::uint32_t i = 0; i < cfg.window + 2; ++i)  // steady state: full window / cache
    dtppo_rt_step(&rt.ctx, &steps[i].agents[0], &steps[i].agents[1], steps[i].n_neighbors, a);
  std::size_t i = 0;
  for (auto _ : st) {
    auto& s = steps[i++ % steps.size()];
    dtppo_rt_step(&rt.ctx, &s.agents[0], &s.agents[1], s.n_neighbors, a);
    benchmark::DoNotOptimize(a);
  }
  const double flops = nominal_flops(cfg);
  st.counters["MFLOP"] = flops / 1e6;
  st.counters["GFLOP/s"] =
      benchmark::Counter(flops * static_cast<double>(st.iterations()) / 1e9, benchmark::Counter::kIsRate);
  st.counters["arena_B"] = static_cast<double>(dtppo_rt_arena_bytes_for_config(&cfg));
  st.counters["eigen_GFLOP/s"] = g_eigen_gflops;
  st.counters["of_roofline"] = benchmark::Counter(
      flops * static_cast<double>(st.iterations()) / 1e9 / g_eigen_gflops, benchmark::Counter::kIsRate);
}
// Fixed point: the same presets, converted with calibration on random episodes.
void BM_RuntimeFixed(benchmark::State& st, const char* preset, std::uint32_t mode) {
  using namespace dtppo::formats;
  ModelConfig cfg{};
  config_preset(preset, &cfg);
  cfg.temporal_mode = mode;
  const auto w = dtppo::reference::random_weights(cfg, 1);
  const Safetensors ck = dtppo::test::reference_checkpoint(cfg, w);
  const auto ep = dtppo::reference::random_episode(cfg, 64, 4, 2);
  const CalibData cd = dtppo::test::calib_from(cfg, {ep});
  ConvertOptions o;
  o.dtype = "fixed";
  o.calib = &cd;
  const auto r = convert_checkpoint(ck, o);
  AlignedBlob blob = aligned_copy(r.blob.data(), r.blob.size());
  std::vector<std::uint8_t> arena(dtppo_rt_arena_bytes_fixed(&cfg) + 16);
  auto* ar = arena.data() + ((16u - (reinterpret_cast<std::uintptr_t>(arena.data()) & 15u)) & 15u);
  const dtppo_rt_feed feed{1, cfg.obs_dim, cfg.n_neighbors, 48000};
  dtppo_rt_ctx ctx;
  if (dtppo_rt_init(&ctx, blob.data(), blob.size, ar, arena.size() - 16, &feed) != DTPPO_RT_OK) {
    st.SkipWithError("init");
    return;
  }
  std::vector<dtppo::test::RtStep> steps;
  for (const auto& s : ep) steps.push_back(dtppo::test::to_rt(s));
  float a[4];
  for (std::uint32_t i = 0; i < cfg.window + 2; ++i)
    dtppo_rt_step(&ctx, &steps[i].agents[0], &steps[i].agents[1], steps[i].n_neighbors, a);
  std::size_t i = 0;
  for (auto _ : st) {
    auto& s = steps[i++ % steps.size()];
    dtppo_rt_step(&ctx, &s.agents[0], &s.agents[1], s.n_neighbors, a);
    benchmark::DoNotOptimize(a);
  }
  st.counters["MFLOP"] = nominal_flops(cfg) / 1e6;
  st.counters["arena_B"] = static_cast<double>(dtppo_rt_arena_bytes_fixed(&cfg));
  st.counters["blob_B"] = static_cast<double>(r.blob.size());
}
BENCHMARK_CAPTURE(BM_RuntimeFixed, paper_window, "paper", 0u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RuntimeFixed, paper_causal, "paper", 1u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RuntimeFixed, mcu_window, "mcu", 0u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_RuntimeFixed, mcu_causal, "mcu", 1u)->Unit(benchmark::kMicrosecond);

BENCHMARK_CAPTURE(BM_Runtime, paper_window, "paper", 0u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Runtime, paper_causal, "paper", 1u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Runtime, quick_window, "quick", 0u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Runtime, quick_causal, "quick", 1u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Runtime, mcu_window, "mcu", 0u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Runtime, mcu_causal, "mcu", 1u)->Unit(benchmark::kMicrosecond);
// fewer neighbours in range: less work (MFLOP stays the nominal 4-neighbour count)
BENCHMARK_CAPTURE(BM_Runtime, paper_window_1_neighbour, "paper", 0u, 1u)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_Runtime, mcu_window_1_neighbour, "mcu", 0u, 1u)->Unit(benchmark::kMicrosecond);

}  // namespace

int main(int argc, char** argv) {
  g_eigen_gflops = measure_eigen();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
