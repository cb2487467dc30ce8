"""Determinism over many steps, and parity between the single env, the vector env and the
Rust loop behind them (PettingZoo's seed test has checked a single step in some releases)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import activepose
from activepose import _activepose
from conftest import same

STEPS = 1500


def trace(seed: int, steps: int = STEPS, **options):
    """Every output of `steps` steps of random actions (action seed fixed), resetting
    without a seed whenever an episode ends."""
    env = activepose.parallel_env(humans=4, max_episode_steps=180, seed=seed, **options)
    rng = np.random.default_rng(7)
    out = [env.reset(seed=seed)]
    episodes = 1
    for _ in range(steps):
        if not env.agents:
            out.append(env.reset())
            episodes += 1
        actions = {a: rng.integers(0, 3, size=3) for a in env.agents}
        out.append(env.step(actions) + (env.state(),))
    return out, episodes


def test_the_same_seed_gives_the_same_1500_steps_bit_for_bit():
    first, episodes = trace(11)
    second, _ = trace(11)
    assert episodes >= 8, "the trace must cross several resets"
    assert len(first) == len(second)
    for t, (a, b) in enumerate(zip(first, second)):
        assert same(a, b), f"the runs differ at output {t}"


def test_another_seed_gives_another_trace():
    first, _ = trace(11, steps=30)
    other, _ = trace(12, steps=30)
    assert not same(first, other)


def test_the_parallel_env_steps_exactly_as_instance_0_of_the_vector_env():
    # VecEnv builds instance k with seed k and resets it with seed * 0x9E3779B9 + k; a
    # finished instance auto-resets on the next step, continuing its own seed stream.
    seed, instances, horizon = 5, 3, 25
    vec = activepose.VecEnv(num_instances=instances, humans=4, max_episode_steps=horizon)
    single = activepose.parallel_env(humans=4, max_episode_steps=horizon, seed=0)
    buffers = vec.reset(seed)
    obs, _ = single.reset(seed=(seed * 0x9E3779B9) % 2**64)
    np.testing.assert_array_equal(buffers.observations[0], np.stack([obs[a] for a in single.agents]))
    rng = np.random.default_rng(3)
    resets = 0
    for _ in range(3 * horizon + 4):
        actions = rng.integers(0, 3, size=(instances, 3, 3))
        buffers = vec.step(actions)
        if single.agents:
            obs, rewards, _, truncations, _ = single.step({a: actions[0, i] for i, a in enumerate(single.agents)})
            assert buffers.rewards[0].tolist() == [rewards[a] for a in single.possible_agents]
            assert buffers.truncations[0].tolist() == [truncations[a] for a in single.possible_agents]
        else:
            obs, _ = single.reset()
            resets += 1
            assert not buffers.rewards[0].any() and not buffers.truncations[0].any()
        np.testing.assert_array_equal(buffers.observations[0], np.stack([obs[a] for a in single.possible_agents]))
        np.testing.assert_array_equal(buffers.states[0], single.state())
    assert resets >= 3, "the run must cross auto-resets"


def test_the_vector_env_does_not_depend_on_the_thread_count_or_on_reused_buffers():
    def run(threads, reuse):
        vec = activepose.VecEnv(num_instances=6, humans=3, max_episode_steps=30, mix_humans=True, threads=threads)
        out = vec.buffers() if reuse else None
        rng = np.random.default_rng(1)
        b = vec.reset(2, out=out)
        seen = []
        for _ in range(70):
            b = vec.step(rng.integers(0, 3, size=(6, 3, 3)), out=out)
            if reuse:
                assert b is out, "out= is written in place and returned"
            seen.append([getattr(b, f).copy() for f in ("observations", "states", "rewards", "terminations", "truncations", "action_masks", "team_rewards", "mpjpe_mm")])
        return seen

    reference = run(1, False)
    assert same(reference, run(2, False))
    assert same(reference, run(2, True))


def test_fresh_vector_buffers_are_new_every_step():
    vec = activepose.VecEnv(num_instances=2, humans=2)
    first = vec.reset(0)
    second = vec.step(np.ones((2, 3, 3), np.int64))
    for field in ("observations", "states", "rewards", "action_masks", "mpjpe_mm"):
        assert not np.shares_memory(getattr(first, field), getattr(second, field))


def test_vector_snapshots_restore_the_batch():
    vec = activepose.VecEnv(num_instances=3, humans=3, max_episode_steps=10)
    rng = np.random.default_rng(4)
    vec.reset(9)
    for _ in range(14):
        vec.step(rng.integers(0, 3, size=(3, 3, 3)))
    snapshot = vec.snapshot()
    actions = rng.integers(0, 3, size=(3, 3, 3))
    expected = vec.step(actions)
    other = activepose.VecEnv(num_instances=3, humans=3, max_episode_steps=10)
    restored = other.restore(snapshot)
    assert restored.observations.shape == (3, 3, 207)
    got = other.step(actions)
    assert same(got.observations, expected.observations) and same(got.rewards, expected.rewards)


def test_the_rust_benchmarks_run():
    config = activepose._config.dumps({"world": {"cameras": 3, "humans": 2}})
    assert _activepose.bench_rust_env("blank", config, steps=50) > 0
    assert _activepose.bench_rust_vec_env("blank", config, 2, steps=3, threads=1) > 0


def test_the_default_config_round_trips():
    text = _activepose.default_env_config_json()
    env = _activepose.Env("blank", text, 0)
    assert json.loads(env.config_json()) == json.loads(text)
    assert activepose.default_env_config() == json.loads(text)


@pytest.mark.parametrize("reward", ["team", "ctcr", "shaped", "team_and_shaped"])
def test_the_reward_choice_picks_what_the_agents_receive(reward):
    env = activepose.parallel_env(humans=3, reward=reward, seed=0)
    env.reset(seed=0)
    _, rewards, _, _, infos = env.step({a: np.array([2, 1, 0]) for a in env.agents})
    for a in env.agents:
        expected = {
            "team": infos[a]["team_reward"],
            "ctcr": infos[a]["ctcr"],
            "shaped": infos[a]["shaped"]["total"],
            "team_and_shaped": infos[a]["team_reward"] + infos[a]["shaped"]["total"],
        }[reward]
        assert rewards[a] == pytest.approx(expected, rel=1e-6, abs=1e-6)
