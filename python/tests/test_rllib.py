"""Ray RLlib: the shared-policy PPO example trains on several env runners (a local Ray
cluster). Skipped, with the reason, when ray[rllib] or torch is not installed."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("torch", reason="torch is not installed: the RLlib example is not tested (pip install -r python/requirements-rllib.txt)")
pytest.importorskip("ray.rllib", reason="ray[rllib] is not installed: the RLlib example is not tested (pip install -r python/requirements-rllib.txt)")


def test_ppo_trains_a_shared_policy_on_two_env_runners():
    from activepose.rllib import train

    results = train(
        iterations=2,
        num_env_runners=2,
        env_config={"cams": 3, "humans": 3, "max_episode_steps": 50},
        train_batch_size=300,
        minibatch_size=100,
        num_epochs=1,
    )
    last = results[-1]
    assert last["training_iteration"] == 2
    assert last["num_env_steps_sampled_lifetime"] >= 2 * 100
    assert math.isfinite(last["env_runners"]["episode_return_mean"])
    # One module for every camera.
    assert set(last["learners"]) - {"__all_modules__"} == {"shared"}


def test_an_rllib_checkpoint_flies_as_a_policy_on_the_packages_episodes(tmp_path):
    """`RLlibPolicy` loads the shared module of a saved algorithm and flies it through
    `run_episode` like the package's own policies: the same seed gives the same episode."""
    import numpy as np

    import activepose
    from activepose.rllib import RLlibPolicy, train

    checkpoint = tmp_path / "ppo"
    train(
        iterations=1,
        num_env_runners=0,
        env_config={"cams": 3, "humans": 2, "max_episode_steps": 30},
        train_batch_size=120,
        minibatch_size=60,
        num_epochs=1,
        checkpoint_dir=str(checkpoint),
    )
    policy = RLlibPolicy(checkpoint)
    env = activepose.parallel_env(cams=3, humans=2, max_episode_steps=30)
    env.reset(seed=3)
    actions = policy.act(env)
    assert actions.shape == (3, 3) and actions.dtype == np.int64
    assert all(env.action_space(a).contains(row) for a, row in zip(env.agents, actions))
    # A relative path loads the same module (RLlib itself takes absolute ones only).
    import os

    assert (RLlibPolicy(os.path.relpath(checkpoint)).act(env) == actions).all()
    first = activepose.run_episode(policy, env, seed=3)
    again = activepose.run_episode(policy, env, seed=3)
    assert repr(first) == repr(again)  # NaN-safe: the same episode, value for value
    assert first["steps"] == 30
    with pytest.raises(FileNotFoundError, match="no RLlib checkpoint"):
        RLlibPolicy(tmp_path)
