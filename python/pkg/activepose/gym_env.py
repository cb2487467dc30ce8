"""A single-agent Gymnasium view of `crowd_pose_v6`: one learned camera among scripted
teammates.

```python
import gymnasium as gym
import activepose  # registers activepose/CrowdPoseSingle-v2

env = gym.make("activepose/CrowdPoseSingle-v2", cams=3, humans=4, teammates="rule_based")
observation, info = env.reset(seed=0)
observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
```
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium.spaces import Box, MultiDiscrete

from . import _activepose
from ._activepose import StepResult
from ._config import build_env, reset_options_json, reset_seed
from ._wrapped import WrapsEnv
from .pettingzoo_env import agent_info

#: The id `import activepose` registers with Gymnasium.
GYM_ID = "activepose/CrowdPoseSingle-v2"


class CrowdPoseSingleAgentEnv(WrapsEnv, gymnasium.Env[np.ndarray, np.ndarray]):
    """One learned camera (`learner`) in a team whose other cameras follow a scripted policy
    (`teammates`: `"rule_based"`, `"fixed"`, `"random"` or `"oracle"`).

    Observation: the learner's float32 observation in `[-2, 2]`; action: its
    `MultiDiscrete([3, 3, 3])` move; reward: what the learner receives (`reward=`: CTCR, team,
    team and shaped, or shaped). The info dict is the learner's PettingZoo info (`action_mask`,
    `team_reward`, `ctcr`, `mpjpe_mm`, ...). The teammates' randomness follows `np_random`, so
    `reset(seed=s)` fixes the whole episode.

    Args:
        scene, cams, humans, reward, seed, **options: as `activepose.parallel_env`.
        learner: index of the learned camera.
        teammates: the scripted policy of the other cameras.
        teammate_options: `radius_m`, `height_m` (rule-based) or `samples` (oracle).
        render_mode: only `None`.
    """

    metadata = {"render_modes": [], "render_fps": 5}

    def __init__(
        self,
        scene: str = "blank",
        cams: int = 3,
        humans: int = 6,
        reward: str = "ctcr",
        learner: int = 0,
        teammates: str = "rule_based",
        teammate_options: dict[str, Any] | None = None,
        render_mode: str | None = None,
        seed: int | None = None,
        **options: Any,
    ) -> None:
        _, self._env = build_env(scene, cams, humans, reward, options, render_mode, seed)
        self.render_mode = render_mode
        if not 0 <= learner < self._env.num_agents:
            raise ValueError(f"learner must be in 0..{self._env.num_agents}, got {learner}")
        self.learner = learner
        self._teammates = _activepose.ScriptedPolicy(teammates, **(teammate_options or {}))
        bound = self._env.bound
        self.observation_space = Box(-bound, bound, (self._env.observation_len,), np.float32)
        self.action_space = MultiDiscrete(self._env.nvec)
        self._last: StepResult | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode (`seed` and `options` as in the parallel env)."""
        super().reset(seed=seed)
        result = self._env.reset(reset_seed(seed), reset_options_json(options))
        self._teammates.reset(int(self.np_random.integers(0, 2**63)))
        self._last = result
        return result.observations[self.learner], self._info(result)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Moves the learner by `action` and the teammates by their policy."""
        # The teammates' rows, and the learner's action as given (the Rust env checks its
        # length and range and reports them in its own words).
        actions: list[Any] = list(self._teammates.act(self._env))
        actions[self.learner] = np.asarray(action).reshape(-1)
        result = self._env.step(actions)
        self._last = result
        return (
            result.observations[self.learner],
            float(result.rewards[self.learner]),
            bool(result.terminated),
            bool(result.truncated),
            self._info(result),
        )

    def _info(self, result: StepResult) -> dict[str, Any]:
        return agent_info(result, self.learner)

    def action_masks(self) -> np.ndarray:
        """The learner's action mask now, flat bool `(components * 3,)`: the hook and the
        layout sb3-contrib's `MaskablePPO` uses for a `MultiDiscrete` space."""
        return self._env.action_mask(self.learner).reshape(-1)

    def render(self) -> None:
        """No renderer: returns `None`."""
        return None

    def close(self) -> None:
        """Nothing to release."""


def single_agent_env(**kwargs: Any) -> CrowdPoseSingleAgentEnv:
    """`CrowdPoseSingleAgentEnv(**kwargs)`: one learned camera among scripted teammates."""
    return CrowdPoseSingleAgentEnv(**kwargs)
