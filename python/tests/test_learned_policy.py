"""The learned policies from Python: `LearnedPolicy` flies a committed checkpoint, carries and
resets its LSTM states, refuses an env it does not fit with `PolicyError`, and `evaluate` runs
learned methods with the same episodes, to the bit, as the CLI's `activepose eval`."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest

import activepose

ROOT = Path(__file__).resolve().parents[2]
# The committed 3-camera policy of the README's quickstart (trained on crowd_pose_v4, where
# action masking was off).
CHECKPOINT = ROOT / "results" / "train" / "ctcr_wdl_3cams" / "checkpoint"
V4 = {"version": "crowd_pose_v4", "action_masking": False}

EVAL_TOML = f"""
env_version = "crowd_pose_v4"
methods = ["rule_based", {{ learned = {{ name = "Ours", checkpoint = "{CHECKPOINT}" }} }}]
scenes = ["blank"]
cameras = [3]
humans = [1, 3]
episodes = 2
steps = 40
seed = 0
"""


def test_a_committed_policy_loads_and_says_what_it_was_trained_on() -> None:
    policy = activepose.LearnedPolicy(CHECKPOINT, name="Ours")
    assert policy.name == "Ours"
    assert policy.env_version == "crowd_pose_v4"
    info = policy.info
    assert info["shape"]["hidden"] == 128 and info["env"]["world"]["cameras"] == 3


def test_the_same_seed_gives_the_same_episode_and_reset_clears_the_lstm() -> None:
    env = activepose.parallel_env(cams=3, humans=3, max_episode_steps=60, **V4)
    policy = activepose.LearnedPolicy(CHECKPOINT)
    first = activepose.run_episode(policy, env, seed=4)
    second = activepose.run_episode(policy, env, seed=4)
    assert first == second
    assert first["steps"] == 60 and first["mpjpe_mm"] < 1000.0
    other = activepose.run_episode(policy, env, seed=5)
    assert other != first


def test_an_env_the_policy_does_not_fit_is_refused_by_name() -> None:
    policy = activepose.LearnedPolicy(CHECKPOINT)
    env = activepose.parallel_env(cams=3, humans=2)  # crowd_pose_v6, the default
    env.reset(seed=0)
    policy.reset(0)
    with pytest.raises(activepose.PolicyError, match="crowd_pose_v4"):
        policy.act(env)
    with pytest.raises(activepose.PolicyError, match="no-such-run"):
        activepose.LearnedPolicy(ROOT / "no-such-run")


def test_evaluate_runs_learned_methods() -> None:
    result = activepose.evaluate(EVAL_TOML)
    learned = [row for row in result.rows if isinstance(row["method"], dict)]
    assert len(result.rows) == 2 * 2 * 2 and len(learned) == 4
    assert all(row["method"]["learned"]["name"] == "Ours" for row in learned)
    assert all(row["mpjpe_mm"] is not None and row["mpjpe_mm"] < 1000.0 for row in learned)


@pytest.mark.skipif(
    not os.path.isfile(os.environ.get("ACTIVEPOSE_BIN", "")),
    reason="set ACTIVEPOSE_BIN to an activepose binary to compare with the CLI",
)
def test_evaluate_gives_the_clis_episodes_to_the_bit(tmp_path: Path) -> None:
    config = tmp_path / "eval.toml"
    config.write_text(EVAL_TOML)
    out = tmp_path / "cli"
    subprocess.run(
        [os.environ["ACTIVEPOSE_BIN"], "eval", "--config", str(config), "--out", str(out), "--quiet"],
        check=True,
        capture_output=True,
    )
    assert activepose.evaluate(config).episodes_csv() == (out / "episodes.csv").read_text()
