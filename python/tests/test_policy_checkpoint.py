"""Checkpoints from numpy arrays, load_checkpoint, convert (f32 and fixed point) and Policy over the env."""

import json
import struct

import numpy as np
import pytest

import dtppo
from conftest import QUICK, SMALL


def random_mlp_checkpoint(path, env, seed=0):
    model = dtppo.model_config("quick", encoder="mlp", obs_dim=env.obs_dim)
    rng = np.random.default_rng(seed)
    tensors = {}
    for name, shape in dtppo.model_tensors(model):
        tensors[name] = (0.1 * rng.standard_normal(shape)).astype(np.float32)
    tensors["norm.mean"] = np.zeros(model["obs_dim"] + 6)
    tensors["norm.var"] = np.full(model["obs_dim"] + 6, 4.0)
    dtppo.save_checkpoint(path, tensors, model, env.decision_hz, env.speed_limit, env.action_mapping, config=env)
    return model, tensors


def write_safetensors(path, arrays):
    """A minimal safetensors writer (no checksum: the reader accepts files without one)."""
    header, blobs, off = {}, [], 0
    for name, a in arrays.items():
        a = np.ascontiguousarray(a, dtype="<f4")
        header[name] = {"dtype": "F32", "shape": list(a.shape), "data_offsets": [off, off + a.nbytes]}
        blobs.append(a.tobytes())
        off += a.nbytes
    h = json.dumps(header).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)) + h + b"".join(blobs))


def calib_from_env(env, steps=40):
    """Decision inputs of drone 0 of env 0 over `steps` decisions (the --calib tensors)."""
    od, fd = env.obs_dim, env.feature_dim
    sd = fd // 5
    rows = []
    env.reset_batch(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(steps):
        rows.append(env._core.features[0, 0].copy().reshape(5, sd))
        env.step_batch(rng.uniform(-1, 1, (env.num_envs, env.drones, 4)))
    f = np.stack(rows)
    return {"obs": f[:, :, 7:7 + od], "rel": f[:, :, 1:7], "prev_action": f[:, :, 7 + od:11 + od],
            "prev_reward": f[:, :, 11 + od], "exists": np.concatenate([np.ones((steps, 1)), f[:, 1:, 0]], axis=1),
            "episode_start": np.eye(1, steps)[0]}


def test_checkpoint_round_trip(tmp_path, small_env):
    ck = tmp_path / "ck.safetensors"
    model, tensors = random_mlp_checkpoint(ck, small_env)
    got = dtppo.load_checkpoint(ck)
    assert got["model"] == model and got["checksummed"] and not got["has_optimizer"]
    assert got["decision_hz"] == 6 and got["speed_limit"] == 1.0 and got["action_mapping"] == "per_axis"
    assert got["config"] is not None
    assert set(got["tensors"]) == set(tensors)
    for name, a in tensors.items():
        assert got["tensors"][name].dtype == np.float32
        assert np.array_equal(got["tensors"][name], np.asarray(a, dtype=np.float32)), name


def test_save_checkpoint_refuses_bad_tensors(tmp_path, small_env):
    model = dtppo.model_config("quick", encoder="mlp")
    good = {n: np.zeros(s, np.float32) for n, s in dtppo.model_tensors(model)}
    args = (model, 6, 1.0, "per_axis")
    missing = dict(good)
    del missing["actor.w1"]
    with pytest.raises(ValueError, match="missing tensor 'actor.w1'"):
        dtppo.save_checkpoint(tmp_path / "a", missing, *args)
    with pytest.raises(ValueError, match="has shape"):
        dtppo.save_checkpoint(tmp_path / "a", {**good, "actor.w1": np.zeros((3, 3))}, *args)
    with pytest.raises(ValueError, match="unexpected tensor 'sp.dec'"):
        dtppo.save_checkpoint(tmp_path / "a", {**good, "sp.dec": np.zeros(64)}, *args)
    with pytest.raises(ValueError, match="finite"):
        dtppo.save_checkpoint(tmp_path / "a", {**good, "actor.b1": np.full(64, np.nan)}, *args)
    with pytest.raises(ValueError, match="action_mapping"):
        dtppo.save_checkpoint(tmp_path / "a", good, model, 6, 1.0, "sideways")
    with pytest.raises(ValueError, match="unknown model field"):
        dtppo.model_config("quick", widht=3)
    with pytest.raises(ValueError):
        dtppo.model_config("huge")
    assert not (tmp_path / "a").exists()


def test_convert_and_fly_f32(tmp_path, small_env):
    env = small_env
    ck, blob = tmp_path / "ck.safetensors", tmp_path / "p.blob"
    random_mlp_checkpoint(ck, env)
    r = dtppo.convert(ck, blob)
    assert r["bytes"] == blob.stat().st_size and r["arena_bytes"] > 0
    with pytest.raises(ValueError, match="also an input"):
        dtppo.convert(ck, ck)
    pol = dtppo.Policy(blob, env=env)
    assert pol.drones == 6 and not pol.fixed and pol.decision_hz == 6 and pol.action_mapping == "per_axis"
    obs = env.reset_batch(seed=0)
    a = pol.step(obs)
    assert a.shape == (2, 3, 4) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    for _ in range(5):
        obs, *_ = env.step_batch(a.astype(np.float64))
        a = pol.step(obs)
    # One drone by itself gives what it gives in the batch (own context, same history).
    one = dtppo.Policy(blob)
    env.reset_batch(seed=0)
    pol.reset()
    f0 = env._core.features[0, 0].copy()
    assert np.array_equal(one.step(f0), pol.step(env._core.features)[0, 0])
    assert np.array_equal(pol.step_drone(0, f0), one.step(f0))
    pol.reset(0)
    pol.reset([1, 2])
    pol.reset(np.repeat(np.array([True, False]), 3))
    with pytest.raises(ValueError, match="finite"):
        pol.step(np.full((6, env.feature_dim), np.nan))
    with pytest.raises(ValueError, match="one row per drone"):
        pol.step(np.zeros((5, env.feature_dim)))
    with pytest.raises(ValueError, match="last dimension"):
        pol.step(np.zeros((6, 10)))
    with pytest.raises(IndexError):
        pol.reset(6)
    # The blob's contract against another sim: the CLI's refusal, naming the key.
    env48 = dtppo.ParallelEnv(config=QUICK, overrides={**SMALL, "sim.decision_hz": 48})
    with pytest.raises(ValueError, match="sim.decision_hz is 48 here, the policy was trained with 6"):
        dtppo.Policy(blob, env=env48)


def test_convert_and_fly_fixed_point(tmp_path, small_env):
    env = small_env
    ck, calib, fblob, blob = (tmp_path / n for n in ("ck.safetensors", "calib.safetensors", "x.blob", "f.blob"))
    random_mlp_checkpoint(ck, env)
    write_safetensors(calib, calib_from_env(env))
    r = dtppo.convert(ck, fblob, dtype="fixed", calib=calib, allow_over_budget=True)
    assert np.isfinite(r["action_max_err"]) and r["report"]
    dtppo.convert(ck, blob)
    fx, f32 = dtppo.Policy(fblob, drones=6), dtppo.Policy(blob, drones=6)
    assert fx.fixed and not f32.fixed
    obs = env.reset_batch(seed=0)
    assert np.max(np.abs(fx.step(obs) - f32.step(obs))) < 0.1
    with pytest.raises(ValueError, match="only used with --dtype fixed"):
        dtppo.convert(ck, tmp_path / "y.blob", calib=calib)


def test_a_checkpoint_of_dtppo_train(tmp_path):
    import subprocess

    from conftest import tool

    run = tmp_path / "run"
    sets = ["train.updates=1", "sim.map.train=[I-10]", "sim.drones=2", "sim.episode.max_seconds=2",
            "ppo.imitation_coef=0", "ppo.minibatches=2", f"run.dir={run}"]
    cmd = [tool("dtppo"), "train", "--config", QUICK]
    for s in sets:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, capture_output=True)
    ck = dtppo.load_checkpoint(run / "checkpoint.safetensors")
    assert ck["has_optimizer"] and ck["checksummed"] and "opt.step" in ck["tensors"]
    assert ck["model"]["encoder"] == "dual_t" and ck["model"]["d_model"] == 64
    assert ck["config"] is not None
    assert ck["tensors"]["sp.pos"].shape == (16, 64) and ck["tensors"]["sp.pos"].dtype == np.float32
    blob = tmp_path / "p.blob"
    dtppo.convert(run / "checkpoint.safetensors", blob)
    env = dtppo.ParallelEnv(config=QUICK, overrides={"sim.map.train": ["I-10"], "sim.drones": 2})
    pol = dtppo.Policy(blob, env=env)
    obs = env.reset_batch(seed=0)
    for _ in range(3):
        obs, *_ = env.step_batch(pol.step(obs).astype(np.float64))
