"""The Python env is the C++ env: identical observations and features for 100 steps on the same config
and actions as tests/env_trace.cpp (py_env_trace, the C++ BatchedEnv without Python)."""

import subprocess

import numpy as np
import pytest

import dtppo
from conftest import QUICK, tool

STEPS = 100


def pattern(t, n):
    k = np.arange(n)[:, None]
    j = np.arange(4)[None, :]
    return (((7 * k + 3 * j + 11 * t) % 21) - 10) / 10.0


@pytest.mark.parametrize("seed", [None, 3])
def test_identical_to_cpp_for_100_steps(tmp_path, seed):
    # quick.yaml draws random start/goal pairs, so the seed shapes every episode.
    sets = ["sim.map.train=[I-10, III-50, II-25]", "sim.drones=3", "sim.episode.max_seconds=8"]
    out = tmp_path / "trace.bin"
    cmd = [tool("py_env_trace"), str(STEPS), str(out)] + ([] if seed is None else ["--seed", str(seed)])
    cmd += ["--config", QUICK]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True)
    env = dtppo.ParallelEnv(config=QUICK, overrides=sets, auto_reset=True)
    n, od, fd = env.num_envs * env.drones, env.obs_dim, env.feature_dim
    ref = np.fromfile(out, dtype="<f8").reshape(STEPS + 1, n * (od + fd))
    env.reset_batch(seed=seed)  # the C++ helper resets once after construction, as here
    ended = 0
    for t in range(STEPS + 1):
        if t > 0:
            _, _, _, _, info = env.step_batch(pattern(t - 1, n))
            ended += int(info["episode_ended"].sum())
        got_obs = env._core.obs.reshape(-1)
        got_feat = env._core.features.reshape(-1)
        assert np.array_equal(got_obs, ref[t, : n * od]), f"obs differ at step {t}"
        assert np.array_equal(got_feat, ref[t, n * od :]), f"features differ at step {t}"
    assert ended >= 3  # 8 s episodes at 6 Hz: the 100 steps cross auto-resets too
