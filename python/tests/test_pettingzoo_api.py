"""The PettingZoo view: PettingZoo's own API, seed and state tests, and the promises of
`CrowdPoseParallelEnv` (spaces, masks, fresh arrays, episode ends)."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, state_test
from pettingzoo.utils import parallel_to_aec

import activepose
from conftest import random_actions


@pytest.mark.parametrize(
    "options",
    [
        {"humans": 6},  # the paper's crowd, full 500-step episodes
        {"humans": 1, "max_episode_steps": 120},
        {"humans": 4, "max_episode_steps": 120, "action_masking": True, "placement": "random"},
        {"cams": 5, "humans": 3, "max_episode_steps": 60, "action_space": "full"},
        {"scene": "school_gym", "humans": 5, "max_episode_steps": 100},
        {"scene": "urban_street", "humans": 6, "max_episode_steps": 100, "motion": {"ema_eta": 0.5, "delay_steps": 1}},
        {"scene": "wilderness", "cams": 2, "humans": 7, "max_episode_steps": 100, "reward": "shaped"},
    ],
)
def test_passes_pettingzoos_parallel_api_test(options):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(activepose.parallel_env(seed=0, **options), num_cycles=1000)
    # parallel_api_test resets with options={"options": 1} to see that options are taken;
    # the env says it ignores that key. Nothing else may warn.
    others = [str(w.message) for w in caught if "not used by crowd_pose_v6" not in str(w.message)]
    assert others == []


def test_passes_pettingzoos_parallel_seed_test():
    # PettingZoo 1.27.0's seed test stops after one step (`any(terminations1)` iterates over
    # the dict's keys); test_determinism.py compares whole runs.
    parallel_seed_test(lambda: activepose.parallel_env(humans=4, max_episode_steps=200))


# api_test resets with options={"options": 1}, which the env reports it ignores, and warns
# that MultiDiscrete is neither Box nor Discrete: both expected, neither a failure.
@pytest.mark.filterwarnings("ignore:reset options \\['options'\\] are not used")
@pytest.mark.filterwarnings("ignore:Action space for each agent probably should be")
def test_passes_pettingzoos_aec_api_and_state_tests_through_parallel_to_aec():
    make = lambda: activepose.parallel_env(humans=3, max_episode_steps=40, seed=1)  # noqa: E731
    api_test(parallel_to_aec(make()), num_cycles=100)
    state_test(parallel_to_aec(make()), make(), num_cycles=30)


def test_agents_spaces_and_state():
    env = activepose.parallel_env(cams=4, humans=2)
    assert env.possible_agents == ["camera_0", "camera_1", "camera_2", "camera_3"]
    assert env.agents == [], "no agents before the first reset"
    assert str(env) == activepose.ENV_ID == "crowd_pose_v6"
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
        assert env.observation_space(a) == gymnasium.spaces.Box(-2.0, 2.0, (207,), np.float32)
        assert env.action_space(a) == gymnasium.spaces.MultiDiscrete([3, 3, 3])
    # One object per agent, so that seeding one agent's space leaves the others alone.
    assert env.action_space("camera_0") is not env.action_space("camera_1")
    observations, infos = env.reset(seed=3)
    assert env.agents == env.possible_agents and env.agents is not env.possible_agents
    for a in env.agents:
        assert observations[a] in env.observation_space(a)
    state = env.state()
    assert state.dtype == np.float32 and state.shape == (165,) and state in env.state_space
    assert env.state() is not state, "state() returns a new array each call"


def test_action_masks_are_in_the_infos_and_drive_sampling(rng):
    env = activepose.parallel_env(humans=6, seed=0)
    _, infos = env.reset(seed=0)
    for i, a in enumerate(env.agents):
        env.action_space(a).seed(i)  # the same actions every run (an episode can end early)
    for _ in range(30):
        if not env.agents:
            break
        for a in env.agents:
            assert isinstance(infos[a]["action_mask"], tuple) and len(infos[a]["action_mask"]) == 3
            mask = np.stack(infos[a]["action_mask"])
            assert mask.dtype == np.int8 and mask.shape == (3, 3)
            assert (mask[:, 1] == 1).all(), "resting is always allowed"
            np.testing.assert_array_equal(mask, env.action_mask(a))
        actions = {a: env.action_space(a).sample(mask=infos[a]["action_mask"]) for a in env.agents}
        for a, act in actions.items():
            assert all(infos[a]["action_mask"][k][c] == 1 for k, c in enumerate(act))
        _, _, _, _, infos = env.step(actions)
    info = infos["camera_0"]
    assert set(info) == {
        "action_mask", "team_reward", "ctcr", "mpjpe_mm", "lost_joints",
        "min_camera_human_distance_m", "shaped",
    }
    assert list(info["shaped"]) == list(activepose.SHAPED_TERMS)


def test_every_step_returns_fresh_arrays(rng):
    env = activepose.parallel_env(humans=3, seed=0)
    obs1, infos1 = env.reset(seed=1)
    kept = {a: o.copy() for a, o in obs1.items()}
    obs2, _, _, _, infos2 = env.step(random_actions(env, rng))
    obs3, _, _, _, _ = env.step(random_actions(env, rng))
    for a in env.agents:
        assert not np.shares_memory(obs1[a], obs2[a])
        assert not np.shares_memory(obs2[a], obs3[a])
        assert not np.shares_memory(infos1[a]["action_mask"][0], infos2[a]["action_mask"][0])
        np.testing.assert_array_equal(obs1[a], kept[a], err_msg="a later step overwrote an earlier observation")
    # Writing into one step's arrays changes nothing the env returns later.
    obs3["camera_0"][:] = 7.0
    assert env.state().max() <= 2.0
    assert not np.shares_memory(env.state(), obs3["camera_0"])


def test_the_episode_ends_for_every_agent_and_then_needs_a_reset(rng):
    env = activepose.parallel_env(humans=2, max_episode_steps=7, seed=0)
    env.reset(seed=0)
    for step in range(1, 8):
        _, rewards, terminations, truncations, _ = env.step(random_actions(env, rng))
        assert set(rewards) == set(activepose.parallel_env().possible_agents)
        assert all(isinstance(r, float) for r in rewards.values())
    assert all(truncations.values()) and not any(terminations.values())
    assert env.agents == []
    with pytest.raises(activepose.NeedsResetError, match=r"^the episode is over \(or was never started\): call reset first$"):
        env.step({})
    env.reset()
    assert env.agents == env.possible_agents


def test_the_target_lost_too_long_is_a_termination():
    # A detector that misses everyone (every box is "too small") loses every joint on every
    # step: the episode terminates after lost_patience (20) bad steps, well before 500.
    env = activepose.parallel_env(humans=1, seed=0, detector={"min_box_height_px": 1e5})
    env.reset(seed=0)
    for step in range(1, 21):
        _, _, terminations, truncations, infos = env.step({a: np.array([1, 1, 1]) for a in env.agents})
        assert infos["camera_0"]["mpjpe_mm"] is None and infos["camera_0"]["lost_joints"] == 14
        assert terminations["camera_0"] == (step == 20) and not truncations["camera_0"]
    assert env.agents == []
    assert env.last_result.terminated and not env.last_result.truncated
    assert np.isnan(env.last_result.target_estimate).all()


def test_reset_options_apply_to_one_episode():
    env = activepose.parallel_env(humans=5, seed=0)
    env.reset(seed=0, options={"humans": 2})
    assert env.raw.people().shape == (2, 14, 3)
    env.reset()
    assert env.raw.people().shape == (5, 14, 3), "the next reset goes back to the config"
    fixed_start = env.raw.cameras()[2].copy()
    env.reset(seed=0, options={"placement": "random"})
    assert not np.allclose(env.raw.cameras()[2], fixed_start)
    with pytest.warns(UserWarning, match="not used by crowd_pose_v6"):
        env.reset(options={"humanz": 3})
    with pytest.raises(activepose.SimError, match="humans"):
        env.reset(options={"humans": 9})


def test_options_reach_the_rust_config():
    env = activepose.parallel_env(cams=2, humans=1, reward="team", max_episode_steps=11, action_masking=True,
                                  motion={"ema_eta": 0.5}, world={"dt_s": 0.1})
    import json

    config = json.loads(env.raw.config_json())
    assert config["world"]["cameras"] == 2 and config["world"]["humans"] == 1
    assert config["reward"] == "team" and config["max_episode_steps"] == 11 and config["action_masking"]
    assert config["world"]["motion"]["ema_eta"] == 0.5 and config["world"]["dt_s"] == 0.1
    env.reset(seed=0)
    _, rewards, _, _, infos = env.step({a: np.array([1, 1, 1]) for a in env.agents})
    assert rewards["camera_0"] == pytest.approx(infos["camera_0"]["team_reward"], rel=1e-6)


def test_snapshot_and_restore_replay_the_episode(rng):
    env = activepose.parallel_env(humans=3, seed=0)
    env.reset(seed=5)
    for _ in range(12):
        env.step(random_actions(env, rng))
    snapshot = env.snapshot()
    actions = random_actions(env, rng)
    expected = env.step(actions)
    other = activepose.parallel_env(humans=3, seed=99)
    other.restore(snapshot)
    assert other.agents == other.possible_agents
    got = other.step(actions)
    for a in env.possible_agents:
        np.testing.assert_array_equal(got[0][a], expected[0][a])
        assert got[1][a] == expected[1][a]


def test_render_mode_other_than_none_is_refused():
    with pytest.raises(ValueError, match="render_mode 'human' is not supported"):
        activepose.parallel_env(render_mode="human")
    assert activepose.parallel_env().render() is None
