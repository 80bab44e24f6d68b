"""Bad input raises a Python exception with the CLI's one-line message; nothing crashes the interpreter."""

import subprocess

import numpy as np
import pytest

import dtppo
from conftest import QUICK, SMALL, tool


def cli_error(*args):
    """The one-line message `dtppo` prints for bad input (after its 'dtppo: ...error: ' prefix)."""
    p = subprocess.run([tool("dtppo"), *args], capture_output=True, text=True)
    assert p.returncode == 2, p.stderr
    line = p.stderr.strip().splitlines()[-1]
    return line.split("error: ", 1)[1]


def test_unknown_config_key_has_the_cli_message():
    with pytest.raises(dtppo.ConfigError) as e:
        dtppo.ParallelEnv(config=QUICK, overrides={"sim.bogus_key": 1})
    assert isinstance(e.value, ValueError)
    assert str(e.value) == cli_error("sim", "run", "--map", "I-10", "--config", QUICK, "--set", "sim.bogus_key=1")
    assert "sim.bogus_key" in str(e.value) and "\n" not in str(e.value)


def test_bad_config_values_and_files(tmp_path):
    with pytest.raises(dtppo.ConfigError) as e:
        dtppo.ParallelEnv(overrides={"sim.drones": "many"})
    assert str(e.value) == cli_error("sim", "run", "--map", "I-10", "--set", "sim.drones=many")
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim:\n  not_a_key: 3\n")
    with pytest.raises(dtppo.ConfigError) as e:
        dtppo.ParallelEnv(config=str(bad))
    assert str(e.value) == cli_error("sim", "run", "--map", "I-10", "--config", str(bad))
    with pytest.raises(dtppo.ConfigError):
        dtppo.ParallelEnv(config=str(tmp_path / "missing.yaml"))
    with pytest.raises(ValueError) as e:
        dtppo.ParallelEnv(overrides={"sim.collision.response": "explode"})
    assert "sim.collision.response" in str(e.value)
    with pytest.raises(ValueError, match="IV-10|scene|map"):
        dtppo.ParallelEnv(maps=["IV-10"])
    with pytest.raises(TypeError):
        dtppo.ParallelEnv(overrides={"sim.drones": object()})


def test_bad_actions(small_env):
    env = small_env
    env.reset_batch()
    with pytest.raises(ValueError, match="shape"):
        env.step_batch(np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match="shape"):
        env.step_batch(np.zeros((5, 4)))
    with pytest.raises(ValueError, match="shape"):
        env.step_batch(np.zeros(4))
    with pytest.raises(TypeError, match="float"):
        env.step_batch(np.zeros((2, 3, 4), dtype=np.int64))
    with pytest.raises(TypeError):
        env.step_batch("fast")
    with pytest.raises(TypeError):
        env.step_batch(None)
    a = np.zeros((2, 3, 4))
    a[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="finite"):
        env.step_batch(a)
    a[1, 2, 0] = np.inf
    with pytest.raises(ValueError, match="finite"):
        env.step_batch(a)
    env.step_batch(np.zeros((2, 3, 4))[:, :, :])  # still usable
    env.step_batch(np.zeros((2, 3, 8))[:, :, ::2])  # a strided view: copied, accepted


def test_bad_dict_actions(small_env):
    env = small_env
    env.reset()
    ok = {a: np.zeros(4) for a in env.agents}
    with pytest.raises(KeyError, match="drone_99"):
        env.step({**ok, "drone_99": np.zeros(4)})
    with pytest.raises(ValueError, match="no action"):
        env.step({"drone_0": np.zeros(4)})
    with pytest.raises(ValueError, match="shape"):
        env.step({**ok, "drone_0": np.zeros(3)})
    with pytest.raises(ValueError, match="finite"):
        env.step({**ok, "drone_0": np.array([np.nan, 0, 0, 0])})
    with pytest.raises(KeyError):
        env.observation_space("pilot")


def test_closed_env():
    env = dtppo.ParallelEnv(config=QUICK, overrides=SMALL)
    obs = env.reset_batch()
    env.close()
    env.close()  # twice is fine
    for call in (lambda: env.step_batch(np.zeros((2, 3, 4))), lambda: env.reset(), lambda: env.episode_metrics(0),
                 lambda: env.step({}), lambda: env.state_hash()):
        with pytest.raises(RuntimeError, match="closed"):
            call()
    assert obs.shape == (2, 3, env.feature_dim) and np.isfinite(obs).all()  # an old view stays readable


def test_bad_indices_and_arguments(small_env):
    with pytest.raises(IndexError):
        small_env.episode_metrics(7)
    with pytest.raises(ValueError, match="threads"):
        dtppo.ParallelEnv(config=QUICK, overrides=SMALL, threads=0)


def test_bad_policy_files(tmp_path):
    with pytest.raises(ValueError, match="cannot open"):
        dtppo.Policy(str(tmp_path / "none.blob"))
    junk = tmp_path / "junk.blob"
    junk.write_bytes(b"\0" * 100)
    with pytest.raises(ValueError, match="not a valid policy blob"):
        dtppo.Policy(str(junk))
    with pytest.raises(ValueError):
        dtppo.Policy(str(junk), drones=0)
    with pytest.raises((ValueError, RuntimeError)):
        dtppo.load_checkpoint(str(junk))
    with pytest.raises(ValueError):
        dtppo.convert(str(junk), str(tmp_path / "out.blob"))
