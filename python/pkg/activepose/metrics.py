"""The paper's pose metrics and evaluation sweeps (Rust: `activepose_pose::metrics`,
`activepose_eval`).

```python
import numpy as np
import activepose

truth = np.zeros((2, 3), np.float32); truth[1, 0] = 1.0
estimate = np.array([[0, 0, 0.1], [np.nan] * 3], np.float32)   # joint 1 lost
m = activepose.frame_metrics(estimate, truth)
print(m["mpjpe_mm"], m["lost_joints"], m["pck3d"][150.0])      # ~100.0 1 0.5

result = activepose.evaluate({"methods": ["fixed", "rule_based"], "cameras": [3],
                              "humans": [2], "episodes": 1, "steps": 20})
print(result.summary_markdown())
```
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from . import _activepose
from ._config import dumps

#: PCK3D thresholds of the paper, millimetres.
PCK_THRESHOLDS_MM: tuple[float, ...] = (50.0, 75.0, 100.0, 125.0, 150.0)


def _joints(array: Any) -> np.ndarray:
    return np.ascontiguousarray(array, dtype=np.float32)


def frame_metrics(
    estimate: Any,
    truth: Any,
    *,
    lost_penalty_mm: float | None = None,
    success_threshold_mm: float = 200.0,
    pck_thresholds_mm: Sequence[float] = PCK_THRESHOLDS_MM,
) -> dict[str, Any]:
    """One frame's metrics. `estimate` and `truth`: `(joints, 3)` in metres; a NaN row in
    `estimate` is a lost joint.

    Returns `joint_errors_mm` (float32, NaN for lost joints), `mpjpe_mm` (over the
    reconstructed joints; `None` when all are lost; with `lost_penalty_mm`, lost joints count
    at that error instead), `lost_joints`, `success` (every joint found and MPJPE <=
    `success_threshold_mm`) and `pck3d` (`{threshold: fraction of all joints within it}`).
    Raises `PoseError` when the joint counts differ.
    """
    return _activepose.frame_metrics(
        _joints(estimate),
        _joints(truth),
        lost_penalty_mm=lost_penalty_mm,
        success_threshold_mm=success_threshold_mm,
        pck_thresholds_mm=[float(t) for t in pck_thresholds_mm],
    )


class MetricAccumulator:
    """Frames into the paper's numbers: mean MPJPE over the frames that have one, success
    rate (every joint found and MPJPE <= the threshold), lost-joint ratio and PCK3D."""

    def __init__(
        self,
        success_threshold_mm: float = 200.0,
        pck_thresholds_mm: Sequence[float] = PCK_THRESHOLDS_MM,
        *,
        lost_penalty_mm: float | None = None,
    ) -> None:
        self._raw = _activepose.MetricAccumulator(
            success_threshold_mm, [float(t) for t in pck_thresholds_mm], lost_penalty_mm=lost_penalty_mm
        )

    def push(self, estimate: Any, truth: Any) -> None:
        """Adds one frame (as `frame_metrics` takes it)."""
        self._raw.push(_joints(estimate), _joints(truth))

    def summary(self) -> dict[str, Any]:
        """`frames`, `mpjpe_mm` (`None` before a frame with a reconstructed joint),
        `success_rate`, `lost_joint_ratio` and `pck3d` (`{threshold: value}`)."""
        return self._raw.summary()


def _pairs(value: Any) -> Any:
    # The Rust summary's (mean, std) pairs arrive as JSON lists; NaN arrives as null.
    if isinstance(value, list) and len(value) == 2 and all(v is None or isinstance(v, (int, float)) for v in value):
        return tuple(float("nan") if v is None else float(v) for v in value)
    return value


class EvalResult:
    """The episodes of a sweep, in the sweep's fixed order, and the tables `activepose eval`
    writes from them."""

    def __init__(self, raw: _activepose.EvalResult) -> None:
        self._raw = raw
        self.config: dict[str, Any] = json.loads(raw.config_json())
        #: One dict per episode (`method`, `scene`, `team`, `cameras`, `humans`, `seed`,
        #: `steps`, `mpjpe_mm` (`None` when nothing was reconstructed), `success_rate_200mm`,
        #: `pck3d_150mm`, `lost_joint_ratio`, `min_camera_human_distance_m`,
        #: `team_reward_mean`, `behaviour`).
        self.rows: list[dict[str, Any]] = json.loads(raw.rows_json())
        #: Mean and standard deviation per setting: `(mean, std)` tuples, NaN where no
        #: episode had a value.
        self.summary: list[dict[str, Any]] = [
            {k: _pairs(v) for k, v in row.items()} for row in json.loads(raw.summary_json())
        ]

    def episodes_csv(self) -> str:
        """`episodes.csv`."""
        return self._raw.episodes_csv()

    def summary_csv(self) -> str:
        """`summary.csv`."""
        return self._raw.summary_csv()

    def summary_markdown(self) -> str:
        """`summary.md`: the paper-style tables and the behaviour statistics."""
        return self._raw.summary_markdown()

    def histograms_csv(self) -> str:
        """`histograms.csv`: the pooled behaviour histograms."""
        return self._raw.histograms_csv()

    def write_figures(self, directory: str | os.PathLike[str]) -> list[Path]:
        """Draws the paper's figures (PNG and SVG) into `directory` (created if missing)."""
        path = Path(directory)
        path.mkdir(parents=True, exist_ok=True)
        return [Path(p) for p in self._raw.write_figures(path)]

    def __len__(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        return f"EvalResult({len(self.rows)} episodes)"


def evaluate(config: dict[str, Any] | str | os.PathLike[str]) -> EvalResult:
    """Runs an evaluation sweep (every method x scene x team x people x seed, one episode
    each, in parallel on every core).

    `config` is an `EvalConfig`: a dict (fields left out take their defaults), a path to a
    TOML file like those in `configs/eval/`, or TOML text. Learned methods (`learned`,
    `learned_per_team`) load their checkpoints and act greedily, as `activepose eval` does:
    the same config gives the same episodes, to the bit.
    """
    if isinstance(config, dict):
        return EvalResult(_activepose.evaluate_json(dumps(config)))
    if isinstance(config, os.PathLike) or (isinstance(config, str) and "\n" not in config and config.endswith(".toml")):
        path = Path(config)
        return EvalResult(_activepose.evaluate_toml(path.read_text(), str(path)))
    if isinstance(config, str):
        return EvalResult(_activepose.evaluate_toml(config, "eval config"))
    raise TypeError(f"config must be a dict, a TOML path or TOML text, not {type(config).__name__}")
