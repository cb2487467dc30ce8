"""Batched rollouts over the Rust `VecEnv`: many environments stepped in parallel threads
(rayon) with the GIL released, outputs written straight into numpy arrays.

Two views:

- `VecEnv`: the batch as it is, `(instances, agents, ...)` arrays in a `VecBuffers`, for
  multi-agent trainers (MAPPO-style: per-agent observations plus each instance's state).
- `CrowdPoseVectorEnv`: a `gymnasium.vector.VectorEnv` with one slot per camera
  (`num_envs = instances * cams`), for single-agent libraries training one policy shared by
  every camera.

Both use Gymnasium's next-step auto-reset: after a step that ends an instance's episode,
the next step resets that instance (its actions are ignored, its rewards are 0 and its
flags false). Do not build a `VecEnv` before `fork()` (its thread pool does not survive one).

```python
import numpy as np
import activepose

envs = activepose.VecEnv(num_instances=8, cams=3, humans=4, threads=2)
buffers = envs.reset(seed=0)
rng = np.random.default_rng(0)
for _ in range(10):
    actions = rng.integers(0, 3, size=(envs.instances, envs.agents, 3))
    buffers = envs.step(actions)          # new arrays every call
print(buffers.observations.shape)          # (8, 3, 207)
```
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.spaces import Box, MultiDiscrete
from gymnasium.vector import AutoresetMode, VectorEnv as GymVectorEnv
from gymnasium.vector.utils import batch_space

from . import _activepose
from ._activepose import ActionOutOfRangeError, ConfigError, VecBuffers
from ._config import dumps, env_config


def _int_actions(actions: Any) -> np.ndarray:
    """`actions` as a C-contiguous int64 array (integers only: floats are refused, not cut)."""
    array = np.asarray(actions)
    if array.size and array.dtype.kind not in "iu":
        raise TypeError(f"actions must be integers, got dtype {array.dtype}")
    if array.size and array.dtype.kind == "u" and array.max() > np.iinfo(np.int64).max:
        raise ActionOutOfRangeError(
            f"actions: component value {array.max()} is outside the int64 range of any action"
        )
    return np.ascontiguousarray(array, dtype=np.int64)


class VecEnv:
    """`num_instances` environments of one config, stepped together.

    Instance `k` is built with seed `k`; `reset(seed)` seeds instance `k` with
    `seed * 0x9E3779B9 + k` (mod 2**64), so the batch's episodes follow from one seed and
    never depend on `threads`.

    Args:
        num_instances: environments in the batch.
        scene, cams, humans, reward, **options: as `activepose.parallel_env`.
        mix_humans: instance `k` holds `1 + k % 6` people (the paper's training mix).
        threads: a pool of this many threads for this batch; `None`: rayon's global pool
            (one thread per core, or `RAYON_NUM_THREADS`).
    """

    def __init__(
        self,
        num_instances: int = 8,
        scene: str = "blank",
        cams: int = 3,
        humans: int = 6,
        reward: str = "ctcr",
        mix_humans: bool = False,
        threads: int | None = None,
        **options: Any,
    ) -> None:
        if "seed" in options:
            raise ConfigError("VecEnv takes no construction seed: instance k is built with seed k")
        config = env_config(cams, humans, reward, options)
        self._raw = _activepose.VecEnv(scene, dumps(config), num_instances, mix_humans, threads)
        # Stepping needs a reset first, every time (the Rust VecEnv would otherwise auto-reset
        # from its construction seeds after one refused step).
        self._started = False
        self.instances: int = self._raw.instances
        self.agents: int = self._raw.agents
        self.observation_len: int = self._raw.observation_len
        self.state_len: int = self._raw.state_len
        self.nvec: list[int] = self._raw.nvec

    @property
    def raw(self) -> _activepose.VecEnv:
        """The Rust batch underneath."""
        return self._raw

    def buffers(self) -> VecBuffers:
        """New zeroed buffers of the right shapes, to reuse through `out=`."""
        return self._raw.buffers()

    def reset(self, seed: int, out: VecBuffers | None = None) -> VecBuffers:
        """Resets every instance from `seed`; writes into `out` (or new buffers) and returns it."""
        buffers = self._raw.reset(int(seed), out)
        self._started = True
        return buffers

    def step(self, actions: Any, out: VecBuffers | None = None) -> VecBuffers:
        """Steps every instance; `actions` are integers, `(instances, agents, components)` or
        flat in that order. Writes into `out` (or new buffers) and returns it.

        With `out=`, the arrays are overwritten in place while the GIL is released: no other
        Python thread may use them during the call."""
        if not self._started:
            raise _activepose.NeedsResetError(
                "the episode is over (or was never started): call reset first"
            )
        return self._raw.step(_int_actions(actions), out)

    def snapshot(self) -> str:
        """Every instance's state as JSON (for checkpoints)."""
        return self._raw.snapshot_json()

    def restore(self, snapshot: str, out: VecBuffers | None = None) -> VecBuffers:
        """Puts the batch back where `snapshot()` was taken; returns what it last returned."""
        buffers = self._raw.restore_json(snapshot, out)
        self._started = True
        return buffers

    def __repr__(self) -> str:
        return repr(self._raw)


class CrowdPoseVectorEnv(GymVectorEnv):
    """`crowd_pose_v6` as a Gymnasium vector env with one slot per camera: slot
    `i * cams + j` is camera `j` of instance `i`, `num_envs = num_instances * cams`, all
    driven by one shared policy.

    Observations `(num_envs, observation_len)` float32, actions `(num_envs, components)`
    int64, rewards float32. Infos: `action_mask` int8 `(num_envs, components, 3)`,
    `team_reward` and `mpjpe_mm` (NaN when every joint was lost) per slot, each with its
    `_key` mask. `states()` gives each instance's centralised-critic state.

    Args: as `VecEnv`.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_instances: int = 8,
        scene: str = "blank",
        cams: int = 3,
        humans: int = 6,
        reward: str = "ctcr",
        mix_humans: bool = False,
        threads: int | None = None,
        **options: Any,
    ) -> None:
        self._vec = VecEnv(num_instances, scene, cams, humans, reward, mix_humans, threads, **options)
        self.num_envs = self._vec.instances * self._vec.agents
        bound = _activepose.OBSERVATION_BOUND
        self.single_observation_space = Box(-bound, bound, (self._vec.observation_len,), np.float32)
        self.single_action_space = MultiDiscrete(self._vec.nvec)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self._buffers: VecBuffers | None = None
        self._present = np.ones(self.num_envs, dtype=np.bool_)

    @property
    def vec(self) -> VecEnv:
        """The batch underneath, with its `(instances, agents, ...)` view."""
        return self._vec

    @property
    def buffers(self) -> VecBuffers | None:
        """The arrays of the last reset or step, unflattened (`None` before the first reset)."""
        return self._buffers

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every instance: from `seed`, or from a seed drawn from `np_random`."""
        super().reset(seed=seed)
        if options:
            raise ConfigError(
                "the vector env takes no reset options: give humans= or mix_humans= when building it"
            )
        start = int(seed) if seed is not None else int(self.np_random.integers(0, 2**63))
        self._buffers = self._vec.reset(start)
        return self._buffers.observations.reshape(self.num_envs, -1), self._infos(self._buffers)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every slot's camera; returns new arrays (views of this step's buffers)."""
        b = self._vec.step(actions)
        self._buffers = b
        n = self.num_envs
        return (
            b.observations.reshape(n, -1),
            b.rewards.reshape(n),
            b.terminations.reshape(n),
            b.truncations.reshape(n),
            self._infos(b),
        )

    def states(self) -> np.ndarray:
        """`(instances, state_len)` float32: each instance's state after the last reset or step
        (slot `s` belongs to instance `s // cams`)."""
        if self._buffers is None:
            raise _activepose.NeedsResetError("the episode is over (or was never started): call reset first")
        return self._buffers.states

    def _infos(self, b: VecBuffers) -> dict[str, Any]:
        n = self.num_envs
        components = len(self._vec.nvec)
        return {
            "action_mask": b.action_masks.view(np.int8).reshape(n, components, 3),
            "_action_mask": self._present.copy(),
            "team_reward": b.team_rewards.reshape(n),
            "_team_reward": self._present.copy(),
            "mpjpe_mm": np.repeat(b.mpjpe_mm, self._vec.agents),
            "_mpjpe_mm": self._present.copy(),
        }

    def render(self) -> None:
        """No renderer."""
        return None

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release."""


def vector_env(**kwargs: Any) -> CrowdPoseVectorEnv:
    """`CrowdPoseVectorEnv(**kwargs)`."""
    return CrowdPoseVectorEnv(**kwargs)
