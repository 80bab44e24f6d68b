"""The API's shapes: PettingZoo ParallelEnv, the batched array API, spaces, config resolution."""

import numpy as np
import pytest

import dtppo
from conftest import QUICK, SMALL


def test_parallel_env_shape(small_env):
    env = small_env
    assert env.num_envs == 2 and env.drones == 3
    assert env.possible_agents == [f"drone_{k}" for k in range(6)]
    assert env.obs_dim == 91 and env.feature_dim == 5 * (7 + 91 + 5)
    assert env.map_names == ["I-10", "III-50"]
    obs, infos = env.reset(seed=3)
    assert env.agents == env.possible_agents
    assert set(obs) == set(env.agents) == set(infos)
    assert obs["drone_0"].shape == (env.feature_dim,) and obs["drone_0"].dtype == np.float64
    assert infos["drone_4"] == {"env": 1, "drone": 1}
    box = env.observation_space("drone_0")
    assert box.shape == (env.feature_dim,) and np.isinf(box.high).all()
    act = env.action_space("drone_5")
    assert act.shape == (4,) and (act.low == -1).all() and (act.high == 1).all()
    rng = np.random.default_rng(0)
    out = env.step({a: env.action_space(a).sample(rng) for a in env.agents})
    assert len(out) == 5
    for d in out:
        assert set(d) <= set(env.possible_agents)
    _, rew, term, trunc, _ = out
    assert all(isinstance(v, float) for v in rew.values())
    assert all(isinstance(v, bool) for v in term.values()) and all(isinstance(v, bool) for v in trunc.values())


def test_episode_runs_to_the_end_in_the_dict_api():
    # A short episode (1 s at 6 Hz = 6 decisions): every agent ends by truncation, then reset again.
    env = dtppo.ParallelEnv(config=QUICK, overrides={**SMALL, "sim.episode.max_seconds": 1.0})
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, term, trunc, infos = env.step({a: np.zeros(4) for a in env.agents})
        steps += 1
    assert steps <= env.max_decision_steps == 6
    assert any("episode" in i for i in infos.values())
    assert set(infos["drone_0"]["episode"]) >= {"success_rate", "collision_free_success_rate", "mean_reward"}
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})
    env.reset()
    assert len(env.agents) == 6


def test_step_batch_returns_views_not_copies(small_env):
    env = small_env
    o0 = env.reset_batch(seed=1)
    a = np.zeros((2, 3, 4))
    obs, rew, term, trunc, info = env.step_batch(a)
    assert obs.shape == (2, 3, env.feature_dim) and rew.shape == (2, 3)
    assert term.dtype == np.bool_ and trunc.dtype == np.bool_
    assert info["episode_ended"].shape == (2,) and info["obs"].shape == (2, 3, 91)
    assert not obs.flags.writeable and not obs.flags.owndata
    obs2, rew2, *_ = env.step_batch(a.reshape(6, 4).astype(np.float32))  # flat rows, float32: accepted
    assert obs2 is obs and rew2 is rew and obs is o0  # the same views, following the env's buffers
    assert np.shares_memory(obs, env.state()) is False  # state() is a copy


def test_same_seed_same_episodes():
    def run(seed):
        env = dtppo.ParallelEnv(config=QUICK, overrides=SMALL)
        first = env.reset_batch(seed=seed).copy()
        rng = np.random.default_rng(7)
        for _ in range(20):
            env.step_batch(rng.uniform(-1, 1, (2, 3, 4)))
        return first, env.state_hash()

    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]
    assert not np.array_equal(a[0], c[0])  # random starts: another seed, other start/goal pairs


def test_threads_give_the_same_results():
    def run(threads):
        env = dtppo.ParallelEnv(config=QUICK, overrides=SMALL, threads=threads, auto_reset=True)
        env.reset_batch(seed=0)
        rng = np.random.default_rng(1)
        for _ in range(30):
            env.step_batch(rng.uniform(-1, 1, (2, 3, 4)))
        return env.state_hash()

    assert run(1) == run(2)


def test_default_maps_are_the_training_maps():
    env = dtppo.ParallelEnv(config=QUICK)
    assert env.map_names == ["I-10", "I-25", "I-50", "II-10", "II-25", "II-50", "III-10", "III-25", "III-50"]
    assert env.drones == 4 and env.decision_hz == 6 and env.speed_limit == 1.0
    assert env.action_mapping == "per_axis"
    assert "decision_hz: 6" in env.config_yaml
    assert "decision_hz: 6" in dtppo.resolved_config(QUICK)
    env2 = dtppo.ParallelEnv(overrides=["sim.drones=2"], maps="II-25")  # no file: the schema defaults
    assert env2.num_envs == 1 and env2.drones == 2 and env2.decision_hz == 48


def test_context_manager_closes():
    with dtppo.ParallelEnv(config=QUICK, overrides=SMALL) as env:
        env.reset()
    assert env.closed


def test_dict_api_with_auto_reset_starts_the_next_episode():
    env = dtppo.ParallelEnv(config=QUICK, overrides={**SMALL, "sim.episode.max_seconds": 1.0}, auto_reset=True)
    env.reset(seed=0)
    ended_at = []
    for t in range(8):  # crosses the 6-decision time limit
        obs, _, _, trunc, infos = env.step({a: np.zeros(4) for a in env.agents})
        assert set(env.agents) <= set(obs)
        if all(trunc.values()):
            ended_at.append(t)
            assert all("final_observation" in i for i in infos.values())
            assert env.agents == env.possible_agents  # every drone flies the next episode
    assert ended_at == [5]
