"""dtppo.ParallelEnv: the batched multi-drone env in the PettingZoo ParallelEnv shape, plus a batched
array API. The simulation is the C++ sim::BatchedEnv, built from the config exactly as ``dtppo train``
builds it (same schema, maps, presets, rewards, collision semantics and error messages)."""

import os

import numpy as np

from . import _core
from .spaces import Box


def _yaml_value(v):
    """A Python value as the YAML text ``--set key=value`` takes."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return v
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_yaml_value(x) for x in v) + "]"
    raise TypeError(f"override values must be bool, int, float, str or a list of them, got {type(v).__name__}")


def config_args(config=None, overrides=None):
    """(files, ["key=value", ...]) from config (a path, a list of paths or None) and overrides (a dict or
    a list of "key=value" strings), merged in order like --config / --set."""
    if config is None:
        files = []
    elif isinstance(config, (str, os.PathLike)):
        files = [os.fspath(config)]
    else:
        files = [os.fspath(f) for f in config]
    if overrides is None:
        sets = []
    elif isinstance(overrides, dict):
        sets = [f"{k}={_yaml_value(v)}" for k, v in overrides.items()]
    elif isinstance(overrides, str):
        sets = [overrides]
    else:
        sets = [str(o) for o in overrides]
    return files, sets


class ParallelEnv:
    """B independent envs (one per map) of N drones each, stepped together.

    Agents are named ``drone_<k>``, k = b * N + i for drone i of env b (env-major, the C++ row order).
    An agent's observation is its feature row (``feature_dim`` doubles: self and 4 neighbour slots, each
    exists | rel_pos | rel_vel | o | a_prev | r_prev; docs/SIM.md); its action is 4 values in [-1, 1].

    config: a YAML path or a list of them (merged in order, like ``--config``); overrides: a dict
    ``{"sim.drones": 2}`` or a list of ``"key=value"`` (like ``--set``); maps: map names (default: the
    config's ``sim.map.train``, one env each); threads: an explicit worker pool for the step (1 = the
    calling thread); auto_reset: an env whose episode ended resets inside the step (vector-env style, what
    ``step_batch`` users usually want); without it the dict API ends agents as PettingZoo does.
    """

    metadata = {"name": "dtppo_parallel_v0", "render_modes": []}

    def __init__(self, config=None, overrides=None, maps=None, threads=1, auto_reset=False):
        self._files, self._sets = config_args(config, overrides)
        if isinstance(maps, str):
            maps = [maps]
        self._core = _core.BatchedEnv(self._files, self._sets, list(maps or []), int(threads), bool(auto_reset))
        self.auto_reset = bool(auto_reset)
        self.num_envs = self._core.num_envs
        self.drones = self._core.drones
        self.obs_dim = self._core.obs_dim
        self.feature_dim = self._core.feature_dim
        self.slot_dim = self.feature_dim // (1 + _core.NEIGHBOURS)
        self.map_names = list(self._core.map_names)
        self.possible_agents = [f"drone_{k}" for k in range(self.num_envs * self.drones)]
        self._index = {a: k for k, a in enumerate(self.possible_agents)}
        self.agents = []
        self._obs_space = Box(-np.inf, np.inf, (self.feature_dim,), np.float64)
        self._act_space = Box(-1.0, 1.0, (_core.ACTION_DIM,), np.float64)
        self._actions = np.zeros((self.num_envs * self.drones, _core.ACTION_DIM))
        self._batch_infos = None

    # ---------------------------------------------------------------- description
    @property
    def config_yaml(self):
        """The fully resolved config (what ``--print-config`` prints)."""
        return self._core.config_yaml

    @property
    def config_json(self):
        """The resolved config as the trainer stores it in checkpoints."""
        return self._core.config_json

    @property
    def decision_hz(self):
        return self._core.decision_hz

    @property
    def speed_limit(self):
        return self._core.speed_limit

    @property
    def action_mapping(self):
        """sim.action_mapping: "velocity_aviary" or "per_axis" (docs/SIM.md)."""
        return self._core.action_mapping

    @property
    def max_decision_steps(self):
        """Decision steps of an episode that hits the time limit."""
        return self._core.max_decision_steps

    def observation_space(self, agent):
        self._check_agent(agent)
        return self._obs_space

    def action_space(self, agent):
        self._check_agent(agent)
        return self._act_space

    def _check_agent(self, agent):
        if agent not in self._index:
            raise KeyError(f"unknown agent {agent!r} (agents are drone_0 .. drone_{len(self.possible_agents) - 1})")

    @property
    def closed(self):
        return self._core.closed

    def close(self):
        self._core.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---------------------------------------------------------------- PettingZoo API
    def reset(self, seed=None, options=None):
        """Resets every env. seed picks the episode streams of the random start/goal draws
        (sim.episode.random_starts; the sim itself has no noise): the same seed gives the same episodes."""
        self._core.reset(None if seed is None else int(seed))
        self.agents = list(self.possible_agents)
        feats = self._core.features.reshape(-1, self.feature_dim).copy()
        observations = {a: feats[k] for k, a in enumerate(self.agents)}
        infos = {a: {"env": k // self.drones, "drone": k % self.drones} for k, a in enumerate(self.agents)}
        return observations, infos

    def step(self, actions):
        """actions: {agent: 4 floats} for every live agent. Returns observations, rewards, terminations,
        truncations, infos (dicts over the agents that were live before the step)."""
        if self._core.closed:
            raise RuntimeError("the env is closed")
        if not self.agents:
            raise RuntimeError("no live agents: call reset()")
        live = self.agents
        live_set = set(live)
        a = self._actions
        a[:] = 0.0
        for agent, act in actions.items():
            k = self._index.get(agent)
            if k is None:
                self._check_agent(agent)
            if agent not in live_set:
                raise ValueError(f"agent {agent!r} is done (terminated or truncated): it takes no action")
            v = np.asarray(act, dtype=np.float64)
            if v.shape != (_core.ACTION_DIM,):
                raise ValueError(f"action of {agent!r} must have shape (4,), got {v.shape}")
            a[k] = v
        missing = [x for x in live if x not in actions]
        if missing:
            raise ValueError(f"no action for live agent {missing[0]!r} ({len(missing)} missing)")
        self._core.step(a)
        N = self.drones
        feats = self._core.features.reshape(-1, self.feature_dim).copy()
        rew = self._core.rewards.reshape(-1)
        term = self._core.terminated.reshape(-1)
        trunc = self._core.truncated.reshape(-1)
        ended = self._core.episode_ended
        final = self._core.final_features.reshape(-1, self.feature_dim) if ended.any() else None
        observations, rewards, terminations, truncations, infos = {}, {}, {}, {}, {}
        gone = set()
        for agent in live:
            k = self._index[agent]
            b = k // N
            observations[agent] = feats[k]
            rewards[agent] = float(rew[k])
            t, u = bool(term[k]), bool(trunc[k])
            info = {"env": b, "drone": k % N}
            if ended[b]:
                info["episode"] = self._core.episode_metrics(b)
                info["final_observation"] = final[k].copy()
                if not t:
                    u = True  # the env's episode is over: every agent still in it ends
            terminations[agent], truncations[agent] = t, u
            infos[agent] = info
            if t or u:
                gone.add(agent)
        # Without auto_reset the ended agents are gone until reset(); with it, every drone of an env that
        # auto-reset starts its next episode (and appears in observations with its first one).
        next_agents = []
        for k, agent in enumerate(self.possible_agents):
            b = k // N
            if self.auto_reset and ended[b]:
                next_agents.append(agent)
                if agent not in observations:
                    observations[agent] = feats[k]
                    infos[agent] = {"env": b, "drone": k % N}
            elif agent in live_set and agent not in gone:
                next_agents.append(agent)
        self.agents = next_agents
        return observations, rewards, terminations, truncations, infos

    def render(self):
        return None

    def state(self):
        """Every agent's feature row, (B*N, feature_dim) (a copy)."""
        return self._core.features.reshape(-1, self.feature_dim).copy()

    # ---------------------------------------------------------------- batched array API
    def reset_batch(self, seed=None):
        """Resets every env; returns the observation view (B, N, feature_dim)."""
        self._core.reset(None if seed is None else int(seed))
        self.agents = list(self.possible_agents)
        return self._core.features

    def step_batch(self, actions):
        """actions: (B, N, 4) or (B*N, 4) floats (float64 C-contiguous is taken without a copy).

        Returns (observations (B, N, feature_dim), rewards (B, N), terminations (B, N) bool,
        truncations (B, N) bool, infos). All are read-only views of the env's buffers, valid until the
        next step (``.copy()`` to keep them); infos holds the views "episode_ended" (B,) bool,
        "final_observations" (B, N, feature_dim: the rows before an auto-reset), "obs" (B, N, obs_dim: o_t
        alone) and "collided" (B, N) bool.
        """
        c = self._core
        c.step(actions)
        if self._batch_infos is None:
            self._batch_infos = {"episode_ended": c.episode_ended, "final_observations": c.final_features,
                                 "obs": c.obs, "collided": c.collided}
        return c.features, c.rewards, c.terminated, c.truncated, self._batch_infos

    def episode_metrics(self, env):
        """The metrics of env's last ended episode (the paper's and the flight outcomes, per-drone means)."""
        return self._core.episode_metrics(int(env))

    def state_hash(self):
        """FNV-1a over every env's dynamic state (the C++ determinism tests' hash)."""
        return self._core.state_hash()
