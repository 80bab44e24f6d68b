// py_env_trace: the C++ BatchedEnv on a config, stepped with a fixed action pattern, for the Python
// determinism test (python/tests/test_determinism.py computes the same actions and compares).
//   py_env_trace STEPS OUT.bin [--seed S] [--config FILE]... [--set KEY=VALUE]...
// --seed S gives env b the episode stream S * 1000003 + b, as dtppo.ParallelEnv.reset(seed=S) does.
// Writes, per step (after reset, then after each step): obs, then features, as little-endian doubles.
// Actions of drone k (global row), component j, step t: ((7k + 3j + 11t) mod 21 - 10) / 10.
#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "config_glue.h"
#include "sim/batched_env.h"

int main(int argc, char** argv) {
  if (argc < 3) {
    std::cerr << "usage: py_env_trace STEPS OUT.bin [--seed S] [--config FILE]... [--set KEY=VALUE]...\n";
    return 2;
  }
  try {
    const int steps = std::stoi(argv[1]);
    std::vector<std::string> files, sets;
    long long seed = -1;
    for (int i = 3; i + 1 < argc; i += 2) {
      const std::string opt = argv[i];
      if (opt == "--seed")
        seed = std::stoll(argv[i + 1]);
      else
        (opt == "--config" ? files : sets).push_back(argv[i + 1]);
    }
    const auto cfg = dtppo::python::resolve_config(files, sets);
    const auto defs = dtppo::python::env_defs_from_config(cfg, {});
    dtppo::sim::BatchedEnv env(defs.sim, defs.maps, /*auto_reset=*/true);
    if (seed >= 0) {
      std::vector<std::uint64_t> ids;
      for (int b = 0; b < env.num_envs(); ++b)
        ids.push_back(static_cast<std::uint64_t>(seed) * 1000003ull + static_cast<std::uint64_t>(b));
      env.set_stream_ids(ids);
    }
    env.reset();
    std::ofstream out(argv[2], std::ios::binary);
    const auto n = static_cast<size_t>(env.total_drones());
    auto dump = [&] {
      out.write(reinterpret_cast<const char*>(env.obs()),
                static_cast<std::streamsize>(sizeof(double) * n * env.obs_dim()));
      out.write(reinterpret_cast<const char*>(env.features()),
                static_cast<std::streamsize>(sizeof(double) * n * env.feature_dim()));
    };
    dump();
    std::vector<double> a(n * 4);
    for (int t = 0; t < steps; ++t) {
      for (size_t k = 0; k < n; ++k)
        for (size_t j = 0; j < 4; ++j)
          a[4 * k + j] = static_cast<double>(
                             static_cast<long>((7 * k + 3 * j + 11 * static_cast<size_t>(t)) % 21) - 10) /
                         10.0;
      env.step(a.data());
      dump();
    }
    return out ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "py_env_trace: error: " << e.what() << "\n";
    return 2;
  }
}
