"""Rust errors arrive as Python exceptions of matching classes, with the Rust messages
(the format strings of `activepose_env::EnvError`, `activepose_sim::SimError`, ...)."""

from __future__ import annotations

import json

import numpy as np
import pytest

import activepose
from activepose import _activepose


def raw_env(**world):
    config = {"world": {"cameras": 3, "humans": 2, **world}}
    return _activepose.Env("blank", json.dumps(config), 0)


def message(excinfo) -> str:
    return str(excinfo.value)


def test_the_exception_classes_mirror_the_rust_errors():
    assert issubclass(activepose.EnvError, activepose.ActivePoseError)
    for cls in (activepose.ActionOutOfRangeError, activepose.WrongShapeError, activepose.NeedsResetError):
        assert issubclass(cls, activepose.EnvError)
    for cls in (activepose.SimError, activepose.PoseError, activepose.EvalError, activepose.ConfigError):
        assert issubclass(cls, activepose.ActivePoseError) and not issubclass(cls, activepose.EnvError)
    assert issubclass(activepose.ActivePoseError, Exception)
    assert activepose.EnvError.__module__ == "activepose"


def test_env_errors_have_the_rust_messages():
    env = raw_env()
    with pytest.raises(activepose.NeedsResetError) as e:
        env.step([[1, 1, 1]] * 3)
    assert message(e) == "the episode is over (or was never started): call reset first"
    env.reset(0)
    with pytest.raises(activepose.ActionOutOfRangeError) as e:
        env.step([[1, 5, 1], [1, 1, 1], [1, 1, 1]])
    assert message(e) == "agent 0: action component 1 = 5 is outside 0..3"
    with pytest.raises(activepose.ActionOutOfRangeError) as e:
        env.step([[1, 1, 1], [1, 1, 1], [1, 1, -2]])
    assert message(e) == "agent 2: action component 2 = -2 is outside 0..3"
    with pytest.raises(activepose.WrongShapeError) as e:
        env.step([[1, 1, 1]] * 2)
    assert message(e) == "actions: got 2, expected 3"
    with pytest.raises(activepose.WrongShapeError) as e:
        env.step([[1, 1], [1, 1, 1], [1, 1, 1]])
    assert message(e) == "actions[0]: got 2, expected 3"
    with pytest.raises(activepose.WrongShapeError) as e:
        env.action_mask(3)
    assert message(e) == "agents: got 4, expected 3"
    # A bad step moves nothing: the episode goes on.
    assert env.steps == 0 and env.running
    env.step(np.ones((3, 3), np.int64))
    assert env.steps == 1


def test_the_parallel_env_raises_the_same_errors():
    env = activepose.parallel_env(humans=2, seed=0)
    with pytest.raises(activepose.NeedsResetError, match=r"^the episode is over \(or was never started\): call reset first$"):
        env.step({})
    env.reset(seed=0)
    actions = {a: np.array([1, 1, 1]) for a in env.agents}
    with pytest.raises(activepose.ActionOutOfRangeError) as e:
        env.step({**actions, "camera_1": np.array([3, 1, 1])})
    assert message(e) == "agent 1: action component 0 = 3 is outside 0..3"
    with pytest.raises(activepose.WrongShapeError, match=r"^actions: got 2, expected 3 \(missing: \['camera_2'\]"):
        env.step({"camera_0": actions["camera_0"], "camera_1": actions["camera_1"]})


def test_config_and_scene_errors_have_the_rust_messages():
    with pytest.raises(activepose.SimError) as e:
        activepose.parallel_env(scene="nope")
    assert message(e) == "unknown scene `nope`; built-in scenes: " + ", ".join(activepose.builtin_scenes())
    assert activepose.builtin_scenes() == ["blank", "school_gym", "urban_street", "wilderness"]
    with pytest.raises(activepose.SimError) as e:
        activepose.parallel_env(cams=9)
    assert message(e) == "env config: `max_cameras` = 8 is outside the allowed range >= world.cameras"
    with pytest.raises(activepose.SimError) as e:
        activepose.parallel_env(humans=9)
    assert message(e) == "world config: `humans` = 9 is outside the allowed range 1..=7"
    with pytest.raises(activepose.ConfigError, match=r"^env config: .*unknown field `max_episode_step`, expected one of"):
        activepose.parallel_env(max_episode_step=5)
    with pytest.raises(activepose.ConfigError, match=r"unknown variant `teamwork`, expected one of `team`, `ctcr`, `shaped`"):
        activepose.parallel_env(reward="teamwork")
    with pytest.raises(activepose.ConfigError, match=r"^env config: world\.detector\.noise: unknown field `noise`, expected one of `noise_scale`"):
        activepose.parallel_env(detector={"noise": 1.0})
    with pytest.raises(activepose.ConfigError, match="give cams= and humans="):
        activepose.parallel_env(world={"cameras": 4})


def test_vector_env_errors_have_the_rust_messages():
    vec = activepose.VecEnv(num_instances=2, humans=2)
    vec.reset(0)
    with pytest.raises(activepose.WrongShapeError) as e:
        vec.step(np.ones((1, 3, 3), np.int64))
    assert message(e) == "actions: got 9, expected 18"
    # The right number of values in the wrong shape is refused too, naming the shapes taken.
    with pytest.raises(activepose.WrongShapeError) as e:
        vec.step(np.ones((3, 3, 2), np.int64))
    assert message(e) == "actions: shape [3, 3, 2], expected [2, 3, 3], [6, 3] or flat"
    bad = np.ones((2, 3, 3), np.int64)
    bad[1, 2, 0] = 4
    with pytest.raises(activepose.ActionOutOfRangeError) as e:
        vec.step(bad)
    assert message(e) == "agent 2: action component 0 = 4 is outside 0..3"
    bad[1, 2, 0] = -1
    with pytest.raises(activepose.ActionOutOfRangeError) as e:
        vec.step(bad)
    assert message(e) == "agent 2: action component 0 = -1 is outside 0..3"
    with pytest.raises(TypeError, match="integers"):
        vec.step(np.ones((2, 3, 3)) * 1.5)
    other = activepose.VecEnv(num_instances=3, humans=2)
    with pytest.raises(activepose.WrongShapeError) as e:
        vec.step(np.ones((2, 3, 3), np.int64), out=other.buffers())
    assert message(e) == "buffers.observations: got 1863, expected 1242"
    with pytest.raises(activepose.WrongShapeError) as e:
        activepose.VecEnv(num_instances=0)
    assert message(e) == "instances: got 0, expected 1"


def test_other_errors_have_the_rust_messages():
    with pytest.raises(activepose.ConfigError) as e:
        activepose.ScriptedPolicy("clever")
    assert message(e) == "unknown scripted policy `clever`; known: fixed, random, rule_based, oracle"
    with pytest.raises(activepose.NeedsResetError):
        activepose.ScriptedPolicy("fixed").act(raw_env())
    with pytest.raises(activepose.PoseError) as e:
        activepose.frame_metrics(np.zeros((2, 3)), np.zeros((3, 3)))
    assert message(e) == "estimate has 2 joints, expected 3 (every view needs the same joints)"
    with pytest.raises(activepose.EvalError) as e:
        activepose.evaluate({"cameras": [40]})
    assert message(e) == "eval config: `cameras` = 40 is outside the allowed range 1..=32"
    with pytest.raises(activepose.EvalError) as e:
        activepose.evaluate({"methods": [{"learned": {"name": "Ours", "checkpoint": "x.ckpt"}}], "cameras": [3],
                             "humans": [1], "episodes": 1, "steps": 2})
    assert message(e).startswith("method `Ours`: x.ckpt: checkpoint: x.ckpt holds no checkpoint (no model.bpk")
    with pytest.raises(activepose.EvalError, match=r"^sweep\.toml: "):
        _activepose.evaluate_toml("methods = [\"telepathy\"]", "sweep.toml")
    with pytest.raises(activepose.ConfigError, match=r"^env snapshot: "):
        raw_env().restore_json("{}")
    with pytest.raises(ValueError, match="expected shape"):
        activepose.frame_metrics(np.zeros((2, 2)), np.zeros((2, 2)))


@pytest.mark.parametrize(
    ("name", "options", "field"),
    [("rule_based", {"radius_m": -5.0}, "radius_m"), ("rule_based", {"height_m": float("nan")}, "height_m"),
     ("oracle", {"samples": 0}, "samples")],
)
def test_scripted_policy_settings_out_of_range_name_the_field(name, options, field):
    with pytest.raises(activepose.ConfigError, match=f"`{field}` = .* is outside the allowed range"):
        activepose.ScriptedPolicy(name, **options)


def test_unsigned_actions_beyond_int64_are_out_of_range_not_wrapped():
    env = activepose.VecEnv(num_instances=1, cams=3, humans=2)
    env.reset(seed=0)
    actions = np.full((1, 3, 3), np.iinfo(np.uint64).max, dtype=np.uint64)
    with pytest.raises(activepose.ActionOutOfRangeError, match="18446744073709551615"):
        env.step(actions)
