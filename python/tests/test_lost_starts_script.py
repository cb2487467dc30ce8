"""scripts/lost-starts.py: what a learned policy's cameras saw in the episodes it lost."""

from __future__ import annotations

import copy
import importlib.util
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from conftest import DATA

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "lost-starts.py"
TINY = DATA / "tiny_recording.json"


def load_script():
    spec = importlib.util.spec_from_file_location("lost_starts", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def one_episode(recording: dict) -> dict:
    """`recording` cut to its first episode, as `simulate --episodes 1` writes it."""
    cut = copy.deepcopy(recording)
    cut["episodes"] = cut["episodes"][:1]
    return cut


def test_camera_centres_are_minus_r_transpose_t():
    script = load_script()
    camera = json.loads(TINY.read_text())["episodes"][0]["steps"][0]["cameras"][0]
    r, t = np.array(camera["R"]), np.array(camera["t"])
    np.testing.assert_allclose(script.camera_centre(camera), -r.T @ t, atol=1e-5)


def test_episode_facts_count_viewers_reconstruction_and_parking():
    script = load_script()
    recording = one_episode(json.loads(TINY.read_text()))
    steps = recording["episodes"][0]["steps"]
    # Only camera 1 detects the target at first; both from the second step.
    target = {"identity": 0}
    other = {"identity": 1}
    steps[0]["detections"] = [[other], [target]]
    for step in steps[1:]:
        step["detections"] = [[target], [other, target]]
    for step in steps:
        step["target_estimate"] = [None] * 14
    steps[-1]["target_estimate"][3] = [0.0, 0.0, 1.0]
    facts = script.episode_facts(recording)
    assert facts["seen_at_start"] == 1
    assert facts["first_two_view"] == steps[1]["step"]
    assert facts["reconstructed"] == pytest.approx(1 / len(steps))
    # Cameras that do not move between the first and the last step moved 0 m.
    for step in steps:
        step["cameras"] = copy.deepcopy(steps[0]["cameras"])
        step["actions"] = steps[0]["actions"]
    parked = script.episode_facts(recording)
    assert parked["moved_m"] == 0.0 and parked["distinct_actions"] == 1


@pytest.mark.skipif(not os.environ.get("ACTIVEPOSE_BIN"), reason="needs ACTIVEPOSE_BIN (an activepose binary)")
def test_the_script_flies_a_committed_policy_and_tabulates_it():
    run = ROOT / "results" / "train" / "mappo_ctcr_2cams"
    out = subprocess.run(
        [sys.executable, str(SCRIPT), str(run), "--seeds", "0-1", "--steps", "110"],
        capture_output=True, text=True, check=True, env=os.environ,
    ).stdout
    rows = [line.split("|")[1:-1] for line in out.splitlines() if line.startswith("| mappo_ctcr_2cams |")]
    assert len(rows) == 3, out  # the summary line, then one line per seed
    # CTCR alone finds the target from both starts: one camera sees it at first, two by step 3.
    # A policy trained before env versions were recorded flies in crowd_pose_v4.
    assert rows[0][1].strip() == "crowd_pose_v4", out
    assert rows[0][2].strip() == "0 of 2 (none)", out
    for seed, row in zip((0, 1), rows[1:]):
        cells = [c.strip() for c in row]
        assert cells[1:4] == [str(seed), "1", "3"], out
        assert 0.5 < float(cells[4]) <= 1.0, out
    assert "Made by `scripts/lost-starts.py" in out
