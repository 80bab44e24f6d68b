#!/usr/bin/env python3
"""Env steps/s from Python against the C++ BatchedEnv, in one run (docs/PYTHON.md, "Speed").

    PYTHONPATH=build/release/python python3 tools/bench_python_env.py [--bin build/release/bin] [--seconds 3]

The C++ side is bench_sim (Google Benchmark, sim/bench): `sim_step` (one env, Scene III 50 %, 8 drones)
and `sim_batched_step/1` (4 envs x 8 drones: I-50, II-50, III-50, III-50-test, one thread). The Python side
flies the same maps with the default sim, random actions drawn in numpy every step (as the C++ loop draws
them), through step_batch (one env, then the batch of 4) and through the PettingZoo dict API (the batch
of 4). Rates are drone-decision-steps per second, per CPU second of the process (so other load on the
machine cancels out of the ratios) and per wall second; C++ and Python alternate `--rounds` times and the
ratios use the medians.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

import dtppo

BATCH = ["I-50", "II-50", "III-50", "III-50-test"]
GPD_PUBLISHED = 1000.0  # gym-pybullet-drones' published figure, env steps/s


def cpp_rates(binary, seconds):
    out = subprocess.run([binary, "--benchmark_filter=^sim_step$|^sim_batched_step/1", "--benchmark_format=json",
                          f"--benchmark_min_time={seconds}"], check=True, capture_output=True, text=True).stdout
    res = {}
    for b in json.loads(out)["benchmarks"]:
        drones = 8 if b["name"] == "sim_step" else 32
        scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3}[b["time_unit"]]
        key = "single" if b["name"] == "sim_step" else "batched"
        res[key] = {"cpu": drones / (b["cpu_time"] * scale), "wall": drones / (b["real_time"] * scale)}
    return res


def py_rate(env, seconds, use_dict=False):
    rng = np.random.default_rng(7)
    shape = (env.num_envs, env.drones, 4)
    n = env.num_envs * env.drones
    env.reset_batch()
    if use_dict:
        env.reset()
    steps = 0
    c0, w0 = time.process_time(), time.perf_counter()
    while time.perf_counter() - w0 < seconds:
        for _ in range(50):
            a = rng.uniform(-1, 1, shape)
            if use_dict:
                if not env.agents:
                    env.reset()
                flat = a.reshape(n, 4)
                env.step({ag: flat[k] for k, ag in enumerate(env.agents)})
            else:
                env.step_batch(a)
        steps += 50
    c1, w1 = time.process_time(), time.perf_counter()
    return {"cpu": steps * n / (c1 - c0), "wall": steps * n / (w1 - w0)}


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    here = os.path.dirname(os.path.abspath(__file__))
    p.add_argument("--bin", default=os.path.join(here, "..", "build", "release", "bin"))
    p.add_argument("--seconds", type=float, default=3.0)
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args()
    binary = os.path.join(args.bin, "bench_sim")
    single = dtppo.ParallelEnv(maps=["III-50"], auto_reset=True)
    batch = dtppo.ParallelEnv(maps=BATCH, auto_reset=True)
    dict_env = dtppo.ParallelEnv(maps=BATCH, auto_reset=True)
    runs = {k: [] for k in ("cpp single", "cpp batched", "py single", "py batched", "py dict")}
    for r in range(args.rounds):
        c = cpp_rates(binary, args.seconds)
        runs["cpp single"].append(c["single"])
        runs["cpp batched"].append(c["batched"])
        runs["py single"].append(py_rate(single, args.seconds))
        runs["py batched"].append(py_rate(batch, args.seconds))
        runs["py dict"].append(py_rate(dict_env, args.seconds, use_dict=True))
        print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)
    med = {k: {m: statistics.median(x[m] for x in v) for m in ("cpu", "wall")} for k, v in runs.items()}
    rows = [("C++ sim_step (1 env x 8 drones)", "cpp single", "cpp single"),
            ("Python step_batch, 1 env x 8 drones", "py single", "cpp single"),
            ("C++ sim_batched_step/1 (4 envs x 8 drones)", "cpp batched", "cpp batched"),
            ("Python step_batch, 4 envs x 8 drones", "py batched", "cpp batched"),
            ("Python step (PettingZoo dicts), 4 envs x 8 drones", "py dict", "cpp batched")]
    print("| path | drone-steps / CPU s | drone-steps / wall s | vs C++ (CPU) | vs C++ (wall) | vs gym-pybullet-drones |")
    print("|---|---:|---:|---:|---:|---:|")
    for label, k, ref in rows:
        m, rm = med[k], med[ref]
        print(f"| {label} | {m['cpu']:,.0f} | {m['wall']:,.0f} | {m['cpu'] / rm['cpu']:.2f} | "
              f"{m['wall'] / rm['wall']:.2f} | {m['wall'] / GPD_PUBLISHED:,.0f}x |")
    print(f"(medians of {args.rounds} alternating rounds of {args.seconds:g} s each; "
          f"{os.cpu_count()} cores; load average {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
