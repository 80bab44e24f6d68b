// model_train_step: forward + backward + grad clipping + Adam over one minibatch, for the paper / quick /
// mcu presets at 64 and 512 samples, 1 and 2 threads; eigen_gemm: an Eigen float GEMM of the size of the
// temporal MLP product of the same minibatch, measured in the same run as the roofline.
// Minibatch layout: segments of 32 sample steps each preceded by L-1 = 19 context steps (window mode), so
// 64 samples = 2 segments = 102 spatial drone-steps; 512 samples = 16 segments = 816 drone-steps.
#include <benchmark/benchmark.h>

#include <Eigen/Core>
#include <ctime>
#include <string>

#include "model/model.h"
#include "model/optimizer.h"
#include "model/synthetic_batch.h"

using namespace dtppo::trainer;

namespace {

const char* kPresets[] = {"paper", "quick", "mcu"};

double process_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

SyntheticBatchSpec spec_for(const ModelConfig& c, int samples) {
  SyntheticBatchSpec s;
  const int per_seg = 32;
  s.n_segments = samples / per_seg;
  s.n_context = c.window - 1;
  s.seg_len = per_seg + s.n_context;
  s.first_ep_step = 100;
  s.episode_restart = -1;
  s.p_absent = 0.25;
  return s;
}

void model_train_step(benchmark::State& state) {
  const ModelConfig c = model_preset(kPresets[state.range(0)]);
  const int samples = static_cast<int>(state.range(1));
  const int threads = static_cast<int>(state.range(2));
  Model<float> m(c);
  m.init(1);
  const Batch<float> b = synthetic_batch<float>(c, spec_for(c, samples), 7);
  Workspace<float> ws(threads);
  Outputs<float> o;
  AdamState<float> opt;
  opt.reset(m.params.size());
  OutputGrads<float> d;
  auto step = [&] {
    m.forward(b, ws, o);
    d.dmu.assign(o.mu.size(), 1e-3f);
    d.dvalue.assign(o.value.size(), 1e-3f);
    d.dpred.assign(o.pred.size(), 1e-4f);
    d.dlog_std.assign(c.act_dim, 1e-3f);
    m.zero_grad();
    m.backward(b, ws, d);
    clip_grad_norm(m.grads.data(), m.grads.size(), 0.5);
    adam_step(m.params.data(), m.grads.data(), opt, AdamConfig{}, 5e-4);
  };
  step();  // sizes the workspace (allocation + first-touch page faults): not timed
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    step();
    benchmark::ClobberMemory();
  }
  // On a shared machine wall time includes waiting for the core; also report the rate per CPU-second of
  // this process (all its threads): with 1 thread that is what an idle core would give.
  const double cpu = process_cpu_seconds() - cpu0;
  const double flops = m.train_flops(b);
  const double it = static_cast<double>(state.iterations());
  state.counters["samples/cpu_s"] = samples * it / cpu;
  state.counters["GFLOP/cpu_s"] = flops * it / cpu * 1e-9;
  state.counters["samples/s"] = benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GFLOP/s"] = benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["drone_steps"] = b.n_steps;
  state.SetLabel(std::string(kPresets[state.range(0)]) + " threads=" + std::to_string(threads));
}

// The temporal MLP up-projection of the minibatch: [samples*L, w] x [w, ratio*w].
void eigen_gemm(benchmark::State& state) {
  const ModelConfig c = model_preset(kPresets[state.range(0)]);
  const int samples = static_cast<int>(state.range(1));
  const int M = samples * c.window, K = c.d_temporal, N = c.mlp_ratio * c.d_temporal;
  using Mat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Mat a = Mat::Random(M, K), w = Mat::Random(N, K), y(M, N);
  y.noalias() = a * w.transpose();
  const double cpu0 = process_cpu_seconds();
  for (auto _ : state) {
    y.noalias() = a * w.transpose();
    benchmark::DoNotOptimize(y.data());
  }
  const double cpu = process_cpu_seconds() - cpu0;
  state.counters["GFLOP/s"] = benchmark::Counter(2.0 * M * N * K * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["GFLOP/cpu_s"] = 2.0 * M * N * K * 1e-9 * static_cast<double>(state.iterations()) / cpu;
  state.SetLabel(std::string(kPresets[state.range(0)]) + " " + std::to_string(M) + "x" + std::to_string(K) + "x" +
                 std::to_string(N));
}

}  // namespace

BENCHMARK(model_train_step)
    ->ArgsProduct({{0, 1, 2}, {64, 512}, {1, 2}})
    ->ArgNames({"preset", "samples", "threads"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
BENCHMARK(eigen_gemm)
    ->ArgsProduct({{0, 1, 2}, {64, 512}})
    ->ArgNames({"preset", "samples"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.3);

BENCHMARK_MAIN();
