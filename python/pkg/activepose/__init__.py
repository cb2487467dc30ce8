"""activepose: camera drones that learn to capture a walking person's 3D pose in a crowd.

The Rust environment `crowd_pose_v6` for Python's MARL libraries:

- `parallel_env(...)`: a PettingZoo `ParallelEnv` (one agent per camera);
- `single_agent_env(...)` / `gymnasium.make("activepose/CrowdPoseSingle-v2")`: one learned
  camera among scripted teammates, a Gymnasium `Env`;
- `VecEnv` and `vector_env(...)`: batched rollouts over the Rust vector env (threads, numpy
  buffers written in place), the latter a Gymnasium `VectorEnv`;
- `ScriptedPolicy`, `LearnedPolicy`, `run_episode`, `frame_metrics`, `MetricAccumulator`,
  `evaluate`: the scripted baselines, the trained policies, the paper's metrics and
  evaluation sweeps;
- `train(config, out)`: the Rust trainer (MAPPO + CTCR + WDL), checkpointed and resumable;
- `read_recording`: `activepose simulate --record` files as numpy arrays;
- `activepose.rllib`: Ray RLlib training with a shared policy (needs ray[rllib], torch).
- `activepose.rigs`: a real rig's 2D keypoints from DeepLabCut's HDF5 (anipose's pose-2d) or
  NumPy arrays, converted to the CSVs `activepose triangulate/ctcr/place --rig` read.

Errors from Rust are raised as the exceptions below, with the Rust messages.
"""

from __future__ import annotations

from typing import Any

import gymnasium as _gymnasium

from ._activepose import (
    ENV_ID,
    OBSERVATION_BOUND,
    ActionOutOfRangeError,
    ActivePoseError,
    ConfigError,
    EnvError,
    EvalError,
    NeedsResetError,
    PolicyError,
    PoseError,
    SimError,
    StepResult,
    TrainError,
    VecBuffers,
    WrongShapeError,
    __version__,
    builtin_scenes,
)
from ._activepose import SHAPED_TERMS as _SHAPED_TERMS
from ._activepose import Env as RawEnv
from ._config import default_env_config
from .baselines import SCRIPTED_POLICIES, LearnedPolicy, ScriptedPolicy, run_episode
from .gym_env import GYM_ID, CrowdPoseSingleAgentEnv, single_agent_env
from .metrics import EvalResult, MetricAccumulator, evaluate, frame_metrics
from .pettingzoo_env import CrowdPoseParallelEnv, parallel_env
from .recording import EpisodeRecording, Recording, read_recording
from .training import train
from .vector import CrowdPoseVectorEnv, VecEnv, vector_env

#: Names of the shaped reward's terms (the columns of `StepResult.shaped`).
SHAPED_TERMS: tuple[str, ...] = tuple(_SHAPED_TERMS)


def conformance_check(
    scene: str = "blank", steps: int = 50, cams: int = 3, humans: int = 6, reward: str = "ctcr", **options: Any
) -> None:
    """Runs the Rust environment's conformance checks (`activepose_env::conformance`) for up
    to `steps` steps on envs built like `parallel_env(scene, cams, humans, reward, **options)`;
    raises `ActivePoseError` saying what to fix when one fails."""
    from . import _activepose
    from ._config import dumps, env_config

    _activepose.conformance_check(scene, dumps(env_config(cams, humans, reward, options)), steps)


if GYM_ID not in _gymnasium.registry:
    # `gymnasium.make(GYM_ID, max_episode_steps=N)` is Gymnasium's own TimeLimit wrapper; the
    # env's horizon (500 steps by default) is its `max_episode_steps` option when built directly.
    _gymnasium.register(
        id=GYM_ID, entry_point="activepose.gym_env:CrowdPoseSingleAgentEnv", max_episode_steps=500
    )

__all__ = [
    "ENV_ID",
    "GYM_ID",
    "OBSERVATION_BOUND",
    "SCRIPTED_POLICIES",
    "SHAPED_TERMS",
    "ActionOutOfRangeError",
    "ActivePoseError",
    "ConfigError",
    "CrowdPoseParallelEnv",
    "CrowdPoseSingleAgentEnv",
    "CrowdPoseVectorEnv",
    "EnvError",
    "EpisodeRecording",
    "EvalError",
    "EvalResult",
    "LearnedPolicy",
    "MetricAccumulator",
    "NeedsResetError",
    "PolicyError",
    "PoseError",
    "RawEnv",
    "Recording",
    "ScriptedPolicy",
    "SimError",
    "StepResult",
    "TrainError",
    "VecBuffers",
    "VecEnv",
    "WrongShapeError",
    "__version__",
    "builtin_scenes",
    "conformance_check",
    "default_env_config",
    "evaluate",
    "frame_metrics",
    "parallel_env",
    "read_recording",
    "run_episode",
    "single_agent_env",
    "train",
    "vector_env",
]
