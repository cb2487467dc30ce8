"""The trainer from Python: a tiny config trains, is stopped by its callback after one
iteration (as a Ctrl-C stops it) and resumes to the same network as an uninterrupted run, its
metrics are the CLI's for the same config and seed, and bad input raises `TrainError`."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import pytest

import activepose

TINY = """
seed = 5
total_env_steps = 24
checkpoint_every = 1
hidden = 16
[env]
max_episode_steps = 6
[env.world]
cameras = 2
[ppo]
instances = 2
fragment_steps = 4
minibatch_sequences = 2
epochs = 1
"""


class Stop(Exception):
    pass


def metrics_without_times(run: Path) -> list[list[str]]:
    """metrics.csv without its wall-time and speed columns."""
    lines = (run / "metrics.csv").read_text().splitlines()
    header = lines[0].split(",")
    keep = [i for i, name in enumerate(header) if not any(t in name for t in ("time", "SPS"))]
    return [[row.split(",")[i] for i in keep] for row in lines]


def test_a_stopped_run_resumes_to_the_uninterrupted_one(tmp_path: Path) -> None:
    rows: list[dict[str, float]] = []
    whole = activepose.train(TINY, tmp_path / "whole", progress=False, callback=rows.append)
    assert whole["finished"] and whole["iterations"] == 3 and whole["env_steps"] == 24
    assert [row["iteration"] for row in rows] == [1.0, 2.0, 3.0]
    assert "pose/mpjpe_mm" in rows[0]

    def stop(row: dict[str, float]) -> None:
        raise Stop(row["iteration"])

    with pytest.raises(Stop):
        activepose.train(TINY, tmp_path / "stopped", progress=False, callback=stop)
    with pytest.raises(activepose.TrainError, match="already holds a run"):
        activepose.train(TINY, tmp_path / "stopped", progress=False)
    # A Ctrl-C (SIGINT) during the run stops it the same way: KeyboardInterrupt, a checkpoint.
    # (Python's own handler, which a process started in the background may lack.)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            activepose.train(TINY, tmp_path / "interrupted", progress=False,
                             callback=lambda row: signal.raise_signal(signal.SIGINT))
    finally:
        signal.signal(signal.SIGINT, previous)
    interrupted = activepose.train(TINY, tmp_path / "interrupted", resume=True, progress=False)
    assert interrupted["iterations"] == 3
    resumed = activepose.train(TINY, tmp_path / "stopped", resume=True, progress=False)
    assert resumed["finished"] and resumed["iterations"] == 3
    assert metrics_without_times(tmp_path / "stopped") == metrics_without_times(tmp_path / "whole")
    model = "checkpoints/iter-000003/model.bpk"
    assert (tmp_path / "stopped" / model).read_bytes() == (tmp_path / "whole" / model).read_bytes()
    # The trained policy flies from Python.
    policy = activepose.LearnedPolicy(tmp_path / "whole")
    env = activepose.parallel_env(cams=2, humans=1, max_episode_steps=5)
    assert activepose.run_episode(policy, env, seed=0)["steps"] == 5


def test_bad_input_is_a_train_error(tmp_path: Path) -> None:
    with pytest.raises(activepose.TrainError, match="total_env_steps"):
        activepose.train(TINY.replace("total_env_steps = 24", "total_env_steps = -3"), tmp_path / "a")
    with pytest.raises(activepose.TrainError, match="no_such_field"):
        activepose.train(TINY + "no_such_field = 1\n", tmp_path / "b")
    with pytest.raises(activepose.ConfigError, match="iterations"):
        activepose.train(TINY, tmp_path / "c", iterations=0)


@pytest.mark.skipif(
    not os.path.isfile(os.environ.get("ACTIVEPOSE_BIN", "")),
    reason="set ACTIVEPOSE_BIN to an activepose binary to compare with the CLI",
)
def test_the_metrics_are_the_clis(tmp_path: Path) -> None:
    config = tmp_path / "tiny.toml"
    config.write_text(TINY)
    subprocess.run(
        [os.environ["ACTIVEPOSE_BIN"], "train", "--config", str(config), "--out", str(tmp_path / "cli"), "--quiet"],
        check=True,
        capture_output=True,
    )
    activepose.train(config, tmp_path / "py", progress=False)
    assert metrics_without_times(tmp_path / "py") == metrics_without_times(tmp_path / "cli")
