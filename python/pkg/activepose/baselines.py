"""The scripted baselines (Rust: `activepose_baselines`) and the learned policies (Rust:
`activepose_train::policy`), acting on any of the package's environments, and a helper that
runs one scored episode.

```python
import activepose

env = activepose.parallel_env(cams=3, humans=4, max_episode_steps=100)
policy = activepose.ScriptedPolicy("rule_based")
print(activepose.run_episode(policy, env, seed=0)["mpjpe_mm"])
```
"""

from __future__ import annotations

import json
import os
import secrets

from typing import Any, Union

import numpy as np

from . import _activepose
from .metrics import MetricAccumulator

#: The scripted policies `ScriptedPolicy` knows.
SCRIPTED_POLICIES: tuple[str, ...] = tuple(_activepose.SCRIPTED_POLICIES)


def raw_env(env: Any) -> _activepose.Env:
    """The Rust `Env` behind `env`: a raw `Env`, the PettingZoo or single-agent env, or a
    wrapper of either (through `.unwrapped`)."""
    if isinstance(env, _activepose.Env):
        return env
    inner = getattr(env, "unwrapped", env)
    raw = getattr(inner, "raw", None)
    if isinstance(raw, _activepose.Env):
        return raw
    raise TypeError(f"not an activepose environment: {type(env).__name__}")


class _TeamPolicy:
    """What every camera team policy offers: a name, `reset(seed)` and `act(env)` (the raw
    policy in `self._raw` does the work)."""

    _raw: Any

    @property
    def name(self) -> str:
        """The policy's name."""
        return self._raw.name

    def reset(self, seed: int) -> None:
        """Starts an episode (a policy that draws reseeds here; a learned one also clears its
        LSTM states)."""
        self._raw.reset(int(seed))

    def act(self, env: Any) -> np.ndarray:
        """Every camera's action now, int64 `(cameras, components)` (a new array)."""
        return self._raw.act(raw_env(env))

    def act_dict(self, env: Any) -> dict[str, np.ndarray]:
        """`act(env)` keyed by PettingZoo agent name (`camera_0`, ...)."""
        return {f"camera_{i}": row for i, row in enumerate(self.act(env))}


class ScriptedPolicy(_TeamPolicy):
    """A scripted camera team: `"fixed"` (never moves), `"random"` (uniform choices),
    `"rule_based"` (cameras spread evenly around the team's estimate of the target at
    `radius_m` and `height_m`) or `"oracle"` (one-step lookahead over `samples` joint actions
    with ground-truth access: an upper reference, not a method).

    The policies read the simulated world, not the observations, so they act on the
    environment itself: `act(env)`.
    """

    def __init__(self, name: str, *, radius_m: float = 2.5, height_m: float = 2.5, samples: int = 16) -> None:
        self._raw = _activepose.ScriptedPolicy(name, radius_m=radius_m, height_m=height_m, samples=samples)

    def __repr__(self) -> str:
        return f"ScriptedPolicy({self.name!r})"


class LearnedPolicy(_TeamPolicy):
    """A trained camera policy: the one network every camera of a team shares, each camera's
    LSTM state carried from step to step (`reset` clears them).

    `path` is a checkpoint folder (`results/train/NAME/checkpoint`) or a run folder (its
    newest whole checkpoint: what `activepose train` writes). `greedy` picks each component's
    most likely choice, as `activepose eval` does; otherwise actions are sampled, seeded by
    `reset`. The policy flies only in the env version it was trained in (`env_version`) and
    with a team its observation fits; `act` raises `PolicyError` otherwise. It acts on the
    environment's latest observations: `act(env)`, as `ScriptedPolicy` does.

    ```python
    policy = activepose.LearnedPolicy("results/train/ctcr_wdl_3cams/checkpoint")
    env = activepose.parallel_env(cams=3, humans=3, version=policy.env_version, action_masking=False)
    print(activepose.run_episode(policy, env, seed=0)["mpjpe_mm"])
    ```
    """

    def __init__(self, path: Union[str, "os.PathLike[str]"], *, greedy: bool = True, name: str | None = None) -> None:
        self._raw = _activepose.LearnedPolicy(os.fspath(path), greedy=greedy, name=name)

    @property
    def env_version(self) -> str:
        """The env version the policy was trained in (`crowd_pose_v6`, ...)."""
        return self._raw.env_version

    @property
    def info(self) -> dict[str, Any]:
        """What the checkpoint records besides the parameters: `shape` (the network's sizes),
        `env` (the env settings of training), `scene`, `iteration`, `env_steps`, `seed`."""
        return json.loads(self._raw.info_json())

    def __repr__(self) -> str:
        return repr(self._raw)


def run_episode(policy: ScriptedPolicy | LearnedPolicy, env: Any, *, seed: int | None = None) -> dict[str, Any]:
    """Runs one episode of the PettingZoo env `env` under `policy` (reset with `seed`, the
    policy reset with `seed or 0`) and scores the target's reconstruction every step.

    Returns `MetricAccumulator.summary()` (`frames`, `mpjpe_mm`, `success_rate`,
    `lost_joint_ratio`, `pck3d`) plus `steps`, `terminated`, `team_reward_mean` and
    `min_camera_human_distance_m` (the episode's smallest).
    """
    base = getattr(env, "unwrapped", env)
    env.reset(seed=seed)
    # Unseeded episodes get a fresh policy stream too (random and oracle draw from it).
    policy.reset(secrets.randbits(63) if seed is None else int(seed))
    metrics = MetricAccumulator()
    team_rewards: list[float] = []
    closest = float("inf")
    terminated = False
    steps = 0
    while env.agents:
        env.step(policy.act_dict(env))
        result = base.last_result
        metrics.push(result.target_estimate, result.target_truth)
        team_rewards.append(float(result.team_reward))
        closest = min(closest, float(result.min_camera_human_distance_m))
        terminated = bool(result.terminated)
        steps += 1
    summary = metrics.summary()
    summary.update(
        steps=steps,
        terminated=terminated,
        team_reward_mean=float(np.mean(team_rewards)) if team_rewards else float("nan"),
        min_camera_human_distance_m=closest,
    )
    return summary
