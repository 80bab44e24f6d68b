"""Shared fixtures of the Python tests (run under ctest: ctest --preset release -R python)."""

import os
import shutil

import pytest

SOURCE_DIR = os.environ.get("DTPPO_SOURCE_DIR", os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
BIN_DIR = os.environ.get("DTPPO_BIN_DIR", os.path.join(SOURCE_DIR, "build", "release", "bin"))
QUICK = os.path.join(SOURCE_DIR, "configs", "quick.yaml")
# Two small maps of the quick setting: keeps every test a fraction of a second per step.
SMALL = {"sim.map.train": ["I-10", "III-50"], "sim.drones": 3}


def tool(name):
    path = os.path.join(BIN_DIR, name)
    if not os.path.exists(path):
        pytest.skip(f"{path} is not built")
    return path


@pytest.fixture
def small_env():
    import dtppo

    env = dtppo.ParallelEnv(config=QUICK, overrides=SMALL)
    yield env
    env.close()
