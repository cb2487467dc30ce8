"""A fuzz test that stays: seeded streams of mutated inputs to the raw env, the PettingZoo env
and the vector env (wrong shapes and dtypes, out-of-range, NaN and infinite values, huge and
negative integers, wrong containers) and bad constructor and reset arguments. Every rejection
must be a named Python exception (activepose's own, or TypeError/ValueError for what is not
an array of integers at all), never a Rust panic, and a rejected call must leave the env
exactly where it was: its next valid step equals the step of a twin env that never saw the
bad input, bit for bit."""

from __future__ import annotations

import json
from typing import Any, Callable

import numpy as np
import pytest

import activepose
from activepose import _activepose
from conftest import same

#: What a rejection may raise: the package's named errors, or Python's own for inputs that are
#: not what the signature takes. A pyo3 PanicException derives from BaseException, not these.
NAMED = (activepose.ActivePoseError, TypeError, ValueError, OverflowError)
CASES_PER_SURFACE = 1500
CAMERAS = 3


def bad_action(rng: np.random.Generator, agents: int) -> Any:
    """A mutated joint action for `agents` cameras of 3 components each."""
    kind = rng.integers(0, 14)
    good = rng.integers(0, 3, size=(agents, 3))
    if kind == 0:
        return good.astype(np.float64) + 0.5
    if kind == 1:
        bad = good.astype(np.float64)
        bad[rng.integers(0, agents), rng.integers(0, 3)] = np.nan
        return bad
    if kind == 2:
        bad = good.astype(np.float64)
        bad[rng.integers(0, agents), rng.integers(0, 3)] = rng.choice([np.inf, -np.inf])
        return bad
    if kind == 3:
        bad = good.copy()
        bad[rng.integers(0, agents), rng.integers(0, 3)] = rng.choice([3, 4, 255, 2**31, 2**40])
        return bad
    if kind == 4:
        bad = good.copy()
        bad[rng.integers(0, agents), rng.integers(0, 3)] = rng.choice([-1, -3, -(2**31)])
        return bad
    if kind == 5:
        return rng.integers(0, 3, size=(agents + rng.integers(1, 3), 3))
    if kind == 6:
        return rng.integers(0, 3, size=(max(agents - 1, 0), 3))
    if kind == 7:
        return rng.integers(0, 3, size=(agents, rng.choice([0, 1, 2, 4, 9])))
    if kind == 8:
        return rng.integers(0, 3, size=(agents, 3, 2))
    if kind == 9:
        return good.astype(np.uint64) + np.uint64(2**63)
    if kind == 10:
        return "left"
    if kind == 11:
        return [[1, 1, "x"]] * agents
    if kind == 12:
        return None
    return good.astype(np.complex128)


def check_rejected(call: Callable[[], Any]) -> str:
    """Runs a call that must be refused; returns the exception's class name."""
    try:
        call()
    except NAMED as error:
        return type(error).__name__
    except BaseException as error:  # noqa: BLE001 - a panic is exactly what this test catches
        pytest.fail(f"not a named exception: {type(error).__name__}: {error}")
    pytest.fail("accepted a bad input")


def raw_pair() -> tuple[_activepose.Env, _activepose.Env]:
    config = json.dumps({"world": {"cameras": CAMERAS, "humans": 3}, "max_episode_steps": 10_000})
    envs = (_activepose.Env("blank", config, 3), _activepose.Env("blank", config, 3))
    for env in envs:
        env.reset(11)
    return envs


def test_the_raw_env_rejects_every_mutated_action_and_stays_where_it_was() -> None:
    rng = np.random.default_rng(20261225)
    fuzzed, twin = raw_pair()
    names: set[str] = set()
    for case in range(CASES_PER_SURFACE):
        bad = bad_action(rng, CAMERAS)
        names.add(check_rejected(lambda: fuzzed.step(bad)))
        if case % 7 == 0:
            good = rng.integers(0, 3, size=(CAMERAS, 3))
            a, b = fuzzed.step(good), twin.step(good)
            assert same(a.observations, b.observations) and same(a.rewards, b.rewards), case
    assert fuzzed.steps == twin.steps
    assert {"ActionOutOfRangeError", "WrongShapeError", "TypeError"} <= names, names


def test_the_parallel_env_rejects_mutated_actions_and_stays_where_it_was() -> None:
    rng = np.random.default_rng(7)
    fuzzed = activepose.parallel_env(cams=CAMERAS, humans=2, max_episode_steps=10_000)
    twin = activepose.parallel_env(cams=CAMERAS, humans=2, max_episode_steps=10_000)
    fuzzed.reset(seed=5)
    twin.reset(seed=5)
    agents = list(fuzzed.agents)
    for case in range(CASES_PER_SURFACE):
        mutated = bad_action(rng, CAMERAS)
        kind = rng.integers(0, 4)
        if kind == 0 and isinstance(mutated, np.ndarray) and mutated.ndim == 2 and len(mutated) == CAMERAS:
            actions: Any = {a: row for a, row in zip(agents, mutated)}
        elif kind == 1:
            actions = {a: rng.integers(0, 3, size=3) for a in agents[:-1]}  # one agent missing
        elif kind == 2:
            actions = {**{a: rng.integers(0, 3, size=3) for a in agents}, "camera_9": np.ones(3, np.int64)}
        else:
            actions = mutated
        check_rejected(lambda: fuzzed.step(actions))
        if case % 7 == 0:
            good = {a: rng.integers(0, 3, size=3) for a in agents}
            a, b = fuzzed.step(good), twin.step(good)
            assert same(a[0], b[0]) and same(a[1], b[1]), case


def test_the_vector_env_rejects_mutated_actions_and_stays_where_it_was() -> None:
    rng = np.random.default_rng(11)
    fuzzed = activepose.VecEnv(num_instances=2, cams=CAMERAS, humans=2)
    twin = activepose.VecEnv(num_instances=2, cams=CAMERAS, humans=2)
    fuzzed.reset(3)
    twin.reset(3)
    for case in range(CASES_PER_SURFACE):
        bad = bad_action(rng, CAMERAS)
        if isinstance(bad, np.ndarray):
            bad = np.stack([bad, bad]) if rng.integers(0, 2) else bad
        check_rejected(lambda: fuzzed.step(bad))
        if case % 7 == 0:
            good = rng.integers(0, 3, size=(2, CAMERAS, 3))
            a, b = fuzzed.step(good), twin.step(good)
            assert same(a.observations.copy(), b.observations.copy()), case


BAD_CONSTRUCTORS: list[dict[str, Any]] = [
    {"cams": 0},
    {"cams": 40},
    {"cams": -1},
    {"humans": 0},
    {"humans": 99},
    {"scene": "atlantis"},
    {"reward": "happiness"},
    {"max_episode_steps": 0},
    {"lost_share_threshold": float("nan")},
    {"lost_share_threshold": 2.0},
    {"human_safe_distance_m": -1.0},
    {"version": "crowd_pose_v99"},
    {"aim": "telepathy"},
    {"placement": "everywhere"},
    {"drone": {"move_step_m": float("inf")}},
    {"detector": {"no_such_field": 1}},
    {"world": {"cameras": 3}},
    {"seed": -4},
    {"seed": 2**70},
]


@pytest.mark.parametrize("options", BAD_CONSTRUCTORS, ids=lambda o: json.dumps(o))
def test_a_bad_constructor_argument_is_a_named_error(options: dict[str, Any]) -> None:
    check_rejected(lambda: activepose.parallel_env(**options))


def test_bad_reset_arguments_are_named_errors_and_the_env_still_resets() -> None:
    env = activepose.parallel_env(cams=2, humans=2, max_episode_steps=20)
    for options in [{"humans": 0}, {"humans": 8}, {"humans": "two"}, {"placement": "moon"}]:
        check_rejected(lambda: env.reset(seed=1, options=options))
    for seed in [-1, 2**64, "zero", 1.5]:
        check_rejected(lambda: env.reset(seed=seed))
    observations, _ = env.reset(seed=1)
    reference, _ = activepose.parallel_env(cams=2, humans=2, max_episode_steps=20).reset(seed=1)
    assert same(observations, reference)
