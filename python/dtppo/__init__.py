"""dtppo: the DTPPO toolkit's simulator, runtime and checkpoints from Python.

    PYTHONPATH=build/release/python python3 -c "import dtppo"

ParallelEnv (the batched multi-drone env, PettingZoo ParallelEnv shape + step_batch), Policy (a runtime
blob, f32 or fixed point), load_checkpoint / save_checkpoint / model_config / model_tensors, convert.
Errors are exceptions carrying the CLI's one-line messages: ConfigError (a ValueError) for a bad config,
ValueError / TypeError for bad input, RuntimeError for failed work. See docs/PYTHON.md.
"""

import os

from . import _core
from ._core import ConfigError
from .checkpoints import convert, load_checkpoint, model_config, model_tensors, save_checkpoint
from .parallel_env import ParallelEnv, config_args
from .spaces import Box

ACTION_DIM = _core.ACTION_DIM
NEIGHBOURS = _core.NEIGHBOURS
OBS_LAYOUT_VERSION = _core.OBS_LAYOUT_VERSION

__all__ = ["ParallelEnv", "Policy", "Box", "ConfigError", "load_checkpoint", "save_checkpoint", "model_config",
           "model_tensors", "convert", "resolved_config"]


class Policy:
    """A runtime blob (``dtppo convert`` output, f32 or fixed point), one runtime context per drone: what
    ``dtppo eval`` flies. step(features) takes the env's feature rows ((drones, feature_dim), (B, N,
    feature_dim), or one row for a one-drone policy) and returns float32 actions clip(mu, -1, 1).

    With env= the blob is checked against the env's sim settings first (decision rate, speed limit,
    action mapping, observation layout: the CLI's message on a mismatch) and drones defaults to the env's.
    """

    def __init__(self, blob_path, drones=None, env=None):
        blob_path = os.fspath(blob_path)
        if env is not None:
            _core.check_blob_contract(blob_path, env._files, env._sets)
            if drones is None:
                drones = env.num_envs * env.drones
        self._core = _core.Policy(blob_path, 1 if drones is None else int(drones))

    def step(self, features):
        return self._core.step(features)

    def step_drone(self, drone, features):
        """One decision of one drone from its feature row; returns its 4 actions."""
        return self._core.step_drone(int(drone), features)

    def reset(self, drones=None):
        """Starts a new episode for all drones (None), one (int), some (a list) or a bool mask (e.g.
        infos["episode_ended"] repeated per drone)."""
        self._core.reset(drones)

    def __getattr__(self, name):  # drones, obs_dim, feature_dim, fixed, decision_hz, speed_limit, ...
        if name == "_core":
            raise AttributeError(name)
        return getattr(self._core, name)


def resolved_config(config=None, overrides=None):
    """The resolved config as YAML (``--print-config``)."""
    files, sets = config_args(config, overrides)
    return _core.resolved_config_yaml(files, sets)
