"""`crowd_pose_v6` as a PettingZoo `ParallelEnv`.

```python
import activepose

env = activepose.parallel_env(cams=3, humans=4, max_episode_steps=50)
observations, infos = env.reset(seed=0)
while env.agents:
    actions = {a: env.action_space(a).sample(mask=infos[a]["action_mask"]) for a in env.agents}
    observations, rewards, terminations, truncations, infos = env.step(actions)
```
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.spaces import Box, MultiDiscrete
from pettingzoo import ParallelEnv

from ._activepose import ENV_ID, SHAPED_TERMS, StepResult, WrongShapeError
from ._config import build_env, reset_options_json, reset_seed
from ._wrapped import WrapsEnv

AgentID = str


def agent_info(result: StepResult, index: int) -> dict[str, Any]:
    """The info dict of agent `index` in a step: `action_mask` (a tuple of one int8 array
    of 3 per action component, 1 = allowed: PettingZoo's convention, ready for
    `action_space.sample(mask=info["action_mask"])`; `np.stack` makes it
    `(components, 3)`), `team_reward`, `ctcr`, `mpjpe_mm` (`None` when every joint is lost:
    infos never hold NaN, so identical runs compare equal), `lost_joints`,
    `min_camera_human_distance_m` and `shaped` (the shaped reward by term)."""
    return {
        "action_mask": tuple(result.action_masks[index].view(np.int8)),
        "team_reward": float(result.team_reward),
        "ctcr": float(result.ctcr[index]),
        "mpjpe_mm": None if result.mpjpe_mm is None else float(result.mpjpe_mm),
        "lost_joints": int(result.lost_joints),
        "min_camera_human_distance_m": float(result.min_camera_human_distance_m),
        "shaped": dict(zip(SHAPED_TERMS, result.shaped[index].tolist())),
    }


def agent_infos(result: StepResult, agents: list[AgentID]) -> dict[AgentID, dict[str, Any]]:
    """Every agent's info dict (see `agent_info`), keyed by agent."""
    masks = result.action_masks.view(np.int8)
    ctcr = result.ctcr.tolist()
    shaped = result.shaped.tolist()
    mpjpe = None if result.mpjpe_mm is None else float(result.mpjpe_mm)
    team_reward = float(result.team_reward)
    lost = int(result.lost_joints)
    closest = float(result.min_camera_human_distance_m)
    return {
        agent: {
            "action_mask": tuple(masks[i]),
            "team_reward": team_reward,
            "ctcr": ctcr[i],
            "mpjpe_mm": mpjpe,
            "lost_joints": lost,
            "min_camera_human_distance_m": closest,
            "shaped": dict(zip(SHAPED_TERMS, shaped[i])),
        }
        for i, agent in enumerate(agents)
    }


class CrowdPoseParallelEnv(WrapsEnv, ParallelEnv[AgentID, np.ndarray, np.ndarray]):
    """Camera drones capturing a walking person's 3D pose (`crowd_pose_v6`), PettingZoo's
    parallel API over the Rust environment.

    Agents are `camera_0 .. camera_{cams-1}`; all act every step and leave together when the
    episode ends (500 steps is a truncation; losing the target for too long a termination).
    Observations are float32 vectors in `[-2, 2]`, actions `MultiDiscrete([3, 3, 3])` (move
    left/stay/right, down/stay/up, back/stay/forward in the camera's frame). Every array
    returned is new: nothing is overwritten by a later call.

    Args:
        scene: a built-in scene (`activepose.builtin_scenes()`) or a scene TOML path.
        cams: cameras (1..=32; observations are padded to `max_cameras`, default 8).
        humans: people, target included (1..=7).
        reward: what each camera receives: `"ctcr"` (its Shapley share of the team reward,
            the paper's method), `"team"` (the team reward), `"team_and_shaped"` (the team
            reward plus the shaped terms: the paper's AirCapRL-style baseline) or `"shaped"`
            (the shaped terms alone).
        render_mode: only `None` (there is no renderer; `activepose simulate --record`
            writes recordings for viewers).
        seed: the construction seed; `None` draws one at random.
        **options: `EnvConfig` fields (`max_episode_steps`, `action_masking`, ...) and world
            fields (`placement`, `action_space`, `motion`, ...); see `docs/python.md`.
    """

    metadata = {"name": ENV_ID, "render_modes": [], "is_parallelizable": True}

    def __init__(
        self,
        scene: str = "blank",
        cams: int = 3,
        humans: int = 6,
        reward: str = "ctcr",
        render_mode: str | None = None,
        seed: int | None = None,
        **options: Any,
    ) -> None:
        self._config, self._env = build_env(scene, cams, humans, reward, options, render_mode, seed)
        self.render_mode = render_mode
        self.possible_agents: list[AgentID] = [f"camera_{i}" for i in range(self._env.num_agents)]
        self.agents: list[AgentID] = []
        bound = self._env.bound
        # One space object per agent, made once: `observation_space(a) is observation_space(a)`,
        # and each can be seeded on its own.
        self.observation_spaces = {
            a: Box(-bound, bound, (self._env.observation_len,), np.float32) for a in self.possible_agents
        }
        self.action_spaces = {a: MultiDiscrete(self._env.nvec) for a in self.possible_agents}
        #: The centralised critic's state space (`state()`).
        self.state_space = Box(-bound, bound, (self._env.state_len,), np.float32)
        self._last: StepResult | None = None

    def observation_space(self, agent: AgentID) -> Box:
        """The observation space of `agent` (the same object on every call)."""
        return self.observation_spaces[agent]

    def action_space(self, agent: AgentID) -> MultiDiscrete:
        """The action space of `agent` (the same object on every call)."""
        return self.action_spaces[agent]

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[AgentID, np.ndarray], dict[AgentID, dict[str, Any]]]:
        """Starts an episode. `seed` reseeds; `None` continues the env's own seed stream.
        `options`: `humans` and `placement` for this episode."""
        result = self._env.reset(reset_seed(seed), reset_options_json(options))
        self._last = result
        self.agents = list(self.possible_agents)
        observations = {a: result.observations[i] for i, a in enumerate(self.agents)}
        return observations, agent_infos(result, self.agents)

    def step(self, actions: dict[AgentID, Any]) -> tuple[
        dict[AgentID, np.ndarray],
        dict[AgentID, float],
        dict[AgentID, bool],
        dict[AgentID, bool],
        dict[AgentID, dict[str, Any]],
    ]:
        """Moves every camera by its action (one index per component). Raises
        `NeedsResetError` after the episode ended, `WrongShapeError` or
        `ActionOutOfRangeError` for bad actions."""
        agents = self.agents
        if not agents:
            self._env.step([])  # raises NeedsResetError, with the Rust message
        if len(actions) != len(agents) or any(a not in actions for a in agents):
            missing = [a for a in agents if a not in actions]
            unknown = [repr(a) for a in actions if a not in agents]
            raise WrongShapeError(
                f"actions: got {len(actions)}, expected {len(agents)} "
                f"(missing: {missing}, unknown: [{', '.join(unknown)}])"
            )
        result = self._env.step([actions[a] for a in agents])
        self._last = result
        observations = {a: result.observations[i] for i, a in enumerate(agents)}
        rewards = dict(zip(agents, result.rewards.tolist()))
        terminated, truncated = bool(result.terminated), bool(result.truncated)
        terminations = dict.fromkeys(agents, terminated)
        truncations = dict.fromkeys(agents, truncated)
        infos = agent_infos(result, agents)
        if terminated or truncated:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """The centralised critic's state, float32 `(state_len,)`, new on every call."""
        return self._env.state()

    def action_mask(self, agent: AgentID) -> np.ndarray:
        """`agent`'s action mask now, int8 `(components, 3)` (as in the infos)."""
        return self._env.action_mask(self.possible_agents.index(agent)).view(np.int8)

    def snapshot(self) -> str:
        """The env's state as JSON (the episode's seed and actions, the seed stream)."""
        return self._env.snapshot_json()

    def restore(self, snapshot: str) -> None:
        """Puts the env back where `snapshot()` was taken (by replaying the episode)."""
        result = self._env.restore_json(snapshot)
        self._last = result
        done = result is None or bool(result.terminated) or bool(result.truncated)
        self.agents = [] if done else list(self.possible_agents)

    def render(self) -> None:
        """No renderer: returns `None` (record episodes with `activepose simulate --record`)."""
        return None

    def close(self) -> None:
        """Nothing to release."""

    def __repr__(self) -> str:
        return f"CrowdPoseParallelEnv({self._env!r})"


def parallel_env(
    scene: str = "blank",
    cams: int = 3,
    humans: int = 6,
    reward: str = "ctcr",
    render_mode: str | None = None,
    **options: Any,
) -> CrowdPoseParallelEnv:
    """`crowd_pose_v6` as a PettingZoo `ParallelEnv` (see `CrowdPoseParallelEnv`)."""
    return CrowdPoseParallelEnv(scene, cams, humans, reward, render_mode, **options)
