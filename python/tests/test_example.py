"""examples/ppo_mlp.py: its first updates run, the exported blob flies like the PyTorch model, and
`dtppo eval` flies it."""

import importlib.util
import os
import subprocess

import numpy as np
import pytest

import dtppo
from conftest import QUICK, SOURCE_DIR, tool

torch = pytest.importorskip("torch", reason="python3-torch is not installed (tools/packages.txt)")


def load_example():
    spec = importlib.util.spec_from_file_location("ppo_mlp", os.path.join(SOURCE_DIR, "examples", "ppo_mlp.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_first_updates_export_and_eval(tmp_path):
    ex = load_example()
    out = tmp_path / "run"
    assert ex.main(["--config", QUICK, "--updates", "2", "--envs", "2", "--rollout-steps", "30", "--out", str(out)]) == 0
    lines = (out / "metrics.csv").read_text().splitlines()
    assert len(lines) == 3 and lines[0].startswith("update,env_steps")
    blob = out / "policy.blob"
    ck = dtppo.load_checkpoint(out / "checkpoint.safetensors")
    assert ck["model"]["encoder"] == "mlp" and ck["metadata"]["trained_by"] == "examples/ppo_mlp.py"

    # The runtime flies what PyTorch computes: rebuild the model from the checkpoint, compare mu.
    env = dtppo.ParallelEnv(config=QUICK, overrides={"sim.map.train": ["I-10", "II-10"]})
    agent = ex.MlpPolicy(ck["model"], -0.5)
    with torch.no_grad():
        for name, a in ck["tensors"].items():
            if name == "norm.mean":
                agent.mean.copy_(torch.from_numpy(a).double())
            elif name == "norm.var":
                agent.var.copy_(torch.from_numpy(a).double())
            elif not name.startswith("pred."):
                agent.p(name).copy_(torch.from_numpy(a))
    pol = dtppo.Policy(blob, env=env)
    obs = env.reset_batch(seed=2)
    worst = 0.0
    for _ in range(10):
        act = pol.step(obs)
        with torch.no_grad():
            mu, _ = agent(torch.from_numpy(obs.reshape(-1, env.feature_dim).copy()))
        worst = max(worst, float(np.max(np.abs(act.reshape(-1, 4) - mu.clamp(-1, 1).numpy()))))
        obs, *_ = env.step_batch(act.astype(np.float64))
    assert worst < 1e-4

    p = subprocess.run([tool("dtppo"), "eval", str(blob), "--config", QUICK, "--maps", "I-0-test", "--episodes", "1"],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
