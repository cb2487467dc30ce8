"""Recordings written by `activepose simulate --record OUT.json` (format
`activepose-recording/1`, docs/recording.md), read into numpy arrays.

```python
import activepose

recording = activepose.read_recording("flight.json")
episode = recording.episodes[0]
print(episode.people.shape)            # (steps, people, 14, 3): true joints, metres
print(episode.target_estimate.shape)   # (steps, 14, 3): the team's estimate, NaN = lost
```
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._activepose import read_recording as _read_recording

#: The format this reader understands.
RECORDING_FORMAT = "activepose-recording/1"

JOINTS = 14


@dataclass(frozen=True)
class EpisodeRecording:
    """One recorded episode, every field stacked over its `T` steps (`C` cameras, `H`
    people, `D` the most detections any camera made in one step: shorter lists are padded,
    with NaN for floats, -1 for identities and False for flags)."""

    #: The episode's seed.
    seed: int
    #: `(T,)` int64: step index (1 after the first step).
    step: np.ndarray
    #: `(T, C, components)` int64: each camera's action (0, 1, 2 = -, 0, +).
    actions: np.ndarray
    #: `(T, C, 3, 3)` float64: intrinsics, pixels.
    K: np.ndarray
    #: `(T, C, 3, 3)` float64: rotation of `camera_from_world` (`x_cam = R x_world + t`).
    R: np.ndarray
    #: `(T, C, 3)` float64: translation of `camera_from_world`, metres.
    t: np.ndarray
    #: `(T, H, 14, 3)` float32: every person's true joints, metres (person 0: the target).
    people: np.ndarray
    #: `(T, 14, 3)` float64: the team's triangulation of the target, NaN for lost joints.
    target_estimate: np.ndarray
    #: `(T,)` float64: the team reward `r(N)`.
    team_reward: np.ndarray
    #: `(T, C)` float64: what each camera received.
    rewards: np.ndarray
    #: `(T, C)` float64: each camera's Shapley value.
    shapley: np.ndarray
    #: `(T, C)` float64: each camera's CTCR.
    ctcr: np.ndarray
    #: `(T, C)` int64: detections per camera.
    det_count: np.ndarray
    #: `(T, C, D)` int64: the identity the camera's ReID assigned (-1: padding).
    det_identity: np.ndarray
    #: `(T, C, D)` int64: who the detection really was (-1: padding).
    det_true_identity: np.ndarray
    #: `(T, C, D, 14, 3)` float32: keypoints `(u, v, confidence)`, pixels (NaN: padding).
    det_keypoints: np.ndarray
    #: `(T, C, D, 14)` bool: whether each joint was really visible (False: padding).
    det_visible: np.ndarray
    #: `(T, C, D, 4)` float32: the box `(xc, yc, w, h)`, pixels (NaN: padding).
    det_bbox: np.ndarray

    @property
    def steps(self) -> int:
        """Steps recorded."""
        return int(self.step.shape[0])

    def target_view(self, t: int, camera: int) -> np.ndarray:
        """`(14, 3)` keypoints of `camera`'s detection labelled as the target (identity 0) at
        step index `t`, or 14 rows of zeros when it has none: the view `activepose ctcr`
        scores (docs/recording.md, "Re-checking a step's reward")."""
        hits = np.flatnonzero(self.det_identity[t, camera] == 0)
        if hits.size == 0:
            return np.zeros((JOINTS, 3), np.float32)
        return self.det_keypoints[t, camera, hits[0]].copy()


@dataclass(frozen=True)
class Recording:
    """A whole recording: what was run and every episode."""

    #: `activepose-recording/1`.
    format: str
    #: The scene's name.
    scene: str
    #: The command that wrote it.
    command: str
    #: The resolved world config (`WorldConfig` as a dict).
    world: dict[str, Any]
    #: The episodes, in order.
    episodes: list[EpisodeRecording]


def read_recording(path: str | os.PathLike[str]) -> Recording:
    """Reads a recording into numpy arrays, with the Rust reader of the `activepose` binary
    (every field checked, the same messages as `activepose view`).

    Raises `ValueError` naming the file, the field and what was expected, for a file that is
    not a readable `activepose-recording/1` recording.
    """
    raw = _read_recording(os.fspath(path))
    return Recording(
        format=raw["format"],
        scene=raw["scene"],
        command=raw["command"],
        world=json.loads(raw["world_json"]),
        episodes=[EpisodeRecording(**episode) for episode in raw["episodes"]],
    )
