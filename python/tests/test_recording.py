"""Recordings (`activepose simulate --record`, docs/recording.md) read into numpy arrays, and
replayed through the Python build.

`data/tiny_recording.json` was written by
`activepose simulate --scene blank --cams 2 --humans 2 --policy random --episodes 2 --steps 3 --seed 0 --record python/tests/data/tiny_recording.json`;
with `ACTIVEPOSE_BIN` naming an `activepose` binary, the test also records a fresh file and
reads it.
"""

from __future__ import annotations

import json
import os
import subprocess

import numpy as np
import pytest

import activepose
from conftest import DATA

TINY = DATA / "tiny_recording.json"


def check(path, episodes: int, steps: int, cameras: int, humans: int) -> None:
    recording = activepose.read_recording(path)
    raw = json.loads(path.read_text())
    assert recording.format == "activepose-recording/1" and recording.scene == "blank"
    assert recording.world["cameras"] == cameras and recording.world["humans"] == humans
    assert len(recording.episodes) == episodes
    for e, episode in enumerate(recording.episodes):
        assert episode.steps == steps and episode.step.tolist() == list(range(1, steps + 1))
        assert episode.actions.shape == (steps, cameras, 3) and episode.actions.dtype == np.int64
        assert episode.K.shape == episode.R.shape == (steps, cameras, 3, 3)
        assert episode.t.shape == (steps, cameras, 3)
        np.testing.assert_allclose(episode.K[..., 2, :], np.broadcast_to([0, 0, 1], (steps, cameras, 3)))
        rrt = np.einsum("tcij,tckj->tcik", episode.R, episode.R)
        np.testing.assert_allclose(rrt, np.broadcast_to(np.eye(3), rrt.shape), atol=1e-5)
        assert episode.people.shape == (steps, humans, 14, 3) and episode.people.dtype == np.float32
        assert episode.target_estimate.shape == (steps, 14, 3)
        assert episode.rewards.shape == episode.shapley.shape == episode.ctcr.shape == (steps, cameras)
        # CTCR is n * phi; the Shapley values add up to r(N) - r(empty set), the same every step.
        np.testing.assert_allclose(episode.ctcr, cameras * episode.shapley, rtol=1e-9, atol=1e-12)
        gap = episode.team_reward - episode.shapley.sum(axis=1)
        assert np.ptp(gap) < 1e-6, gap
        d = episode.det_identity.shape[2]
        assert episode.det_keypoints.shape == (steps, cameras, d, 14, 3)
        for t in range(steps):
            for c in range(cameras):
                n = episode.det_count[t, c]
                assert (episode.det_identity[t, c, n:] == -1).all()
                assert np.isnan(episode.det_keypoints[t, c, n:]).all()
                assert np.isfinite(episode.det_keypoints[t, c, :n]).all()
                step = raw["episodes"][e]["steps"][t]
                target = [det for det in step["detections"][c] if det["identity"] == 0]
                expected = target[0]["keypoints"] if target else np.zeros((14, 3))
                np.testing.assert_allclose(episode.target_view(t, c), expected)
            # null target joints are NaN rows; found ones are the recorded numbers.
            for j, joint in enumerate(raw["episodes"][e]["steps"][t]["target_estimate"]):
                if joint is None:
                    assert np.isnan(episode.target_estimate[t, j]).all()
                else:
                    np.testing.assert_allclose(episode.target_estimate[t, j], joint)


def test_reads_the_committed_tiny_recording():
    check(TINY, episodes=2, steps=3, cameras=2, humans=2)


def test_a_file_of_another_format_is_refused(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "activepose-recording/0", "episodes": []}))
    with pytest.raises(ValueError, match=r"bad.json: format: `activepose-recording/0` is not a recording format"):
        activepose.read_recording(bad)


def test_a_bad_field_is_named_by_the_rust_reader(tmp_path):
    raw = json.loads(TINY.read_text())
    raw["episodes"][1]["steps"][2]["ctcr"] = [0.5]
    bad = tmp_path / "short.json"
    bad.write_text(json.dumps(raw))
    with pytest.raises(ValueError, match=r"episodes\[1\]\.steps\[2\]\.ctcr: has 1 entries, expected 2"):
        activepose.read_recording(bad)


@pytest.mark.skipif(
    not os.path.isfile(os.environ.get("ACTIVEPOSE_BIN", "")),
    reason="set ACTIVEPOSE_BIN to an activepose binary to record a fresh file",
)
def test_reads_a_fresh_recording_of_the_cli(tmp_path):
    out = tmp_path / "fresh.json"
    subprocess.run(
        [os.environ["ACTIVEPOSE_BIN"], "simulate", "--scene", "blank", "--cams", "3", "--humans", "3",
         "--policy", "random", "--episodes", "1", "--steps", "4", "--seed", "1", "--record", str(out)],
        check=True, capture_output=True,
    )
    check(out, episodes=1, steps=4, cameras=3, humans=3)


def test_the_python_build_replays_the_clis_episode_bit_for_bit():
    """`data/fixed_urban_street.json` is `activepose simulate --scene urban_street --cams 3
    --humans 3 --policy fixed --episodes 1 --steps 6 --seed 4 --record ...`: a separately
    compiled binary. `simulate` runs its episodes through the env, so an env of the recorded
    world, reset with the episode's seed and stepped with the recorded actions, puts every
    person's joints and every camera exactly where the CLI recorded them, and triangulates
    the same estimate from the same detections. Like the simulator's golden digest, this
    holds on one machine kind (libm may round differently elsewhere)."""
    path = DATA / "fixed_urban_street.json"
    recording = activepose.read_recording(path)
    episode = recording.episodes[0]
    config = {"world": recording.world, "max_episode_steps": 1000, "lost_patience": 1000}
    env = activepose.RawEnv(recording.scene, json.dumps(config), episode.seed)
    env.reset(seed=episode.seed)
    for k in range(episode.steps):
        result = env.step(episode.actions[k].tolist())
        assert env.steps == k + 1
        np.testing.assert_array_equal(env.people(), episode.people[k])
        np.testing.assert_array_equal(result.target_truth, episode.people[k][0])
        np.testing.assert_array_equal(result.target_estimate, episode.target_estimate[k].astype(np.float32))
        _, r, t = env.cameras()
        np.testing.assert_array_equal(r, episode.R[k].astype(np.float32))
        np.testing.assert_array_equal(t, episode.t[k].astype(np.float32))
