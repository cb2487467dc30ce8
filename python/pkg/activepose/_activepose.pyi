"""Type stubs of the native module `activepose._activepose` (Rust, PyO3).

Every array a method returns is new unless the method says it writes into `out`.
"""

import os
import pathlib
from typing import Any, Callable, Sequence, final

import numpy as np
import numpy.typing as npt

ENV_ID: str
"""The environment id, `crowd_pose_v6`."""
OBSERVATION_BOUND: float
"""Largest magnitude of an observation or state value (2.0)."""
SHAPED_TERMS: list[str]
"""Names of the shaped reward's terms, the columns of `StepResult.shaped`."""
SCRIPTED_POLICIES: list[str]
"""Names `ScriptedPolicy` accepts."""
__version__: str

class ActivePoseError(Exception):
    """Base class of every error activepose raises."""

class EnvError(ActivePoseError):
    """An environment call failed (Rust: `activepose_env::EnvError`)."""

class ActionOutOfRangeError(EnvError):
    """An action component outside its range."""

class WrongShapeError(EnvError):
    """The wrong number of actions, components, agents or buffer elements."""

class NeedsResetError(EnvError):
    """`step` before `reset`, or after the episode ended."""

class SimError(ActivePoseError):
    """A scene or config value the simulator rejects, or an unknown scene."""

class PoseError(ActivePoseError):
    """Bad input to a metric or triangulation."""

class EvalError(ActivePoseError):
    """A sweep that cannot run."""

class ConfigError(ActivePoseError):
    """A config or option that does not parse."""

class PolicyError(ActivePoseError):
    """A learned policy that cannot be loaded or does not fit an environment."""

class TrainError(ActivePoseError):
    """A training run that cannot start or go on."""

@final
class StepResult:
    """What `Env.reset` and `Env.step` return (rows in agent order)."""

    @property
    def observations(self) -> npt.NDArray[np.float32]:
        """`(agents, observation_len)`, values in `[-2, 2]`."""
    @property
    def rewards(self) -> npt.NDArray[np.float32]:
        """`(agents,)`: what each agent receives (0 after a reset)."""
    @property
    def terminated(self) -> bool:
        """The target was lost too long (every agent)."""
    @property
    def truncated(self) -> bool:
        """The episode reached `max_episode_steps` (every agent)."""
    @property
    def action_masks(self) -> npt.NDArray[np.bool_]:
        """`(agents, components, 3)`: which choices are safe."""
    @property
    def team_reward(self) -> float:
        """The team reward `r(N)`."""
    @property
    def ctcr(self) -> npt.NDArray[np.float64]:
        """`(agents,)`: each camera's CTCR."""
    @property
    def mpjpe_mm(self) -> float | None:
        """The target's MPJPE over reconstructed joints, mm; `None` when all are lost."""
    @property
    def lost_joints(self) -> int:
        """Lost joints of the target."""
    @property
    def min_camera_human_distance_m(self) -> float:
        """Smallest camera-to-person distance, metres."""
    @property
    def shaped(self) -> npt.NDArray[np.float32]:
        """`(agents, 8)`: the shaped reward by term (`SHAPED_TERMS`)."""
    @property
    def target_estimate(self) -> npt.NDArray[np.float32] | None:
        """`(14, 3)` metres, NaN rows for lost joints; `None` after a reset."""
    @property
    def target_truth(self) -> npt.NDArray[np.float32]:
        """`(14, 3)`: the target's true joints, metres."""

class Env:
    """One `crowd_pose_v6` environment."""

    def __init__(self, scene: str, config_json: str, seed: int) -> None: ...
    @property
    def id(self) -> str:
        """`crowd_pose_v6`."""
    @property
    def num_agents(self) -> int:
        """Cameras."""
    @property
    def observation_len(self) -> int:
        """Length of one observation."""
    @property
    def state_len(self) -> int:
        """Length of the state."""
    @property
    def bound(self) -> float:
        """The Box spaces' bound."""
    @property
    def nvec(self) -> list[int]:
        """Choices per action component."""
    @property
    def running(self) -> bool:
        """Whether an episode is running."""
    @property
    def steps(self) -> int:
        """Steps of the running (or just finished) episode."""
    @property
    def scene(self) -> str:
        """The scene's name."""
    def config_json(self) -> str:
        """The resolved `EnvConfig` as JSON."""
    def reset(self, seed: int | None = None, options_json: str | None = None) -> StepResult:
        """Starts an episode (`seed`: reseed; `None`: the env's own seed stream)."""
    def step(self, actions: Sequence[Sequence[int]] | npt.NDArray[np.integer]) -> StepResult:
        """One sequence of component indices per agent."""
    def state(self) -> npt.NDArray[np.float32]:
        """`(state_len,)`: the centralised critic's state."""
    def action_mask(self, agent: int) -> npt.NDArray[np.bool_]:
        """`(components, 3)`: `agent`'s action mask."""
    def masked_action(self, agent: int, action: Sequence[int]) -> list[int]:
        """What `action_masking` makes of `action`."""
    def people(self) -> npt.NDArray[np.float32]:
        """`(people, 14, 3)`: every person's true joints, metres."""
    def cameras(
        self,
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        """`(K, R, t)`: `(cameras, 3, 3)`, `(cameras, 3, 3)`, `(cameras, 3)`."""
    def snapshot_json(self) -> str:
        """The env's state as JSON."""
    def restore_json(self, snapshot_json: str) -> StepResult | None:
        """Restores a snapshot; returns what the env had last returned."""

@final
class VecBuffers:
    """The arrays a `VecEnv` writes (instance-major, then agent-major)."""

    @property
    def observations(self) -> npt.NDArray[np.float32]:
        """`(instances, agents, observation_len)`."""
    @property
    def states(self) -> npt.NDArray[np.float32]:
        """`(instances, state_len)`."""
    @property
    def rewards(self) -> npt.NDArray[np.float32]:
        """`(instances, agents)`."""
    @property
    def terminations(self) -> npt.NDArray[np.bool_]:
        """`(instances, agents)`."""
    @property
    def truncations(self) -> npt.NDArray[np.bool_]:
        """`(instances, agents)`."""
    @property
    def action_masks(self) -> npt.NDArray[np.bool_]:
        """`(instances, agents, components, 3)`."""
    @property
    def team_rewards(self) -> npt.NDArray[np.float32]:
        """`(instances, agents)`."""
    @property
    def mpjpe_mm(self) -> npt.NDArray[np.float32]:
        """`(instances,)`, NaN when every joint was lost."""

class VecEnv:
    """A batch of environments with next-step auto-reset."""

    def __init__(
        self,
        scene: str,
        config_json: str,
        instances: int,
        mix_humans: bool = False,
        threads: int | None = None,
    ) -> None: ...
    @property
    def instances(self) -> int:
        """Environments."""
    @property
    def agents(self) -> int:
        """Agents per environment."""
    @property
    def observation_len(self) -> int:
        """Length of one observation."""
    @property
    def state_len(self) -> int:
        """Length of one state."""
    @property
    def nvec(self) -> list[int]:
        """Choices per action component."""
    def buffers(self) -> VecBuffers:
        """New zeroed buffers."""
    def reset(self, seed: int, out: VecBuffers | None = None) -> VecBuffers:
        """Resets every instance; writes into `out` when given."""
    def step(self, actions: npt.NDArray[np.int64], out: VecBuffers | None = None) -> VecBuffers:
        """Steps every instance; writes into `out` when given."""
    def snapshot_json(self) -> str:
        """Every instance's state as JSON."""
    def restore_json(self, snapshot_json: str, out: VecBuffers | None = None) -> VecBuffers:
        """Restores a snapshot; writes the last outputs into `out` when given."""

class ScriptedPolicy:
    """`fixed`, `random`, `rule_based` or `oracle`."""

    def __init__(
        self, name: str, *, radius_m: float = 2.5, height_m: float = 2.5, samples: int = 16
    ) -> None: ...
    @property
    def name(self) -> str:
        """The policy's name."""
    def reset(self, seed: int) -> None:
        """Starts an episode."""
    def act(self, env: Env) -> npt.NDArray[np.int64]:
        """`(agents, components)`: every camera's action now."""

class LearnedPolicy:
    """A trained camera policy (a checkpoint or run folder)."""

    def __init__(self, path: str | os.PathLike[str], *, greedy: bool = True, name: str | None = None) -> None: ...
    @property
    def name(self) -> str:
        """The policy's name in tables."""
    @property
    def env_version(self) -> str:
        """The env version the policy was trained in."""
    def info_json(self) -> str:
        """The checkpoint's shapes and training env settings, as JSON."""
    def reset(self, seed: int) -> None:
        """Starts an episode (clears the LSTM states)."""
    def act(self, env: Env) -> npt.NDArray[np.int64]:
        """`(agents, components)`: every camera's action now."""

class MetricAccumulator:
    """Frames into the paper's numbers."""

    def __init__(
        self,
        success_threshold_mm: float = 200.0,
        pck_thresholds_mm: Sequence[float] = ...,
        *,
        lost_penalty_mm: float | None = None,
    ) -> None: ...
    def push(self, estimate: npt.NDArray[np.float32], truth: npt.NDArray[np.float32]) -> None:
        """Adds one frame (`(joints, 3)` float32 each, NaN rows lost)."""
    def summary(self) -> dict[str, object]:
        """`frames`, `mpjpe_mm`, `success_rate`, `lost_joint_ratio`, `pck3d`."""

@final
class EvalResult:
    """The episodes of a sweep."""

    def config_json(self) -> str:
        """The resolved config as JSON."""
    def rows_json(self) -> str:
        """The episodes as JSON."""
    def summary_json(self) -> str:
        """Mean and standard deviation per setting as JSON."""
    def episodes_csv(self) -> str:
        """`episodes.csv`."""
    def summary_csv(self) -> str:
        """`summary.csv`."""
    def summary_markdown(self) -> str:
        """`summary.md`."""
    def histograms_csv(self) -> str:
        """`histograms.csv`."""
    def write_figures(self, dir: str | os.PathLike[str]) -> list[pathlib.Path]:
        """Draws the figures into the existing folder `dir`."""
    def __len__(self) -> int: ...

def builtin_scenes() -> list[str]:
    """The built-in scene names."""

def default_env_config_json() -> str:
    """The default `EnvConfig` as JSON."""

def conformance_check(scene: str, config_json: str, steps: int = 50) -> None:
    """Runs the environment conformance checks; raises `ActivePoseError` on a failure."""

def bench_rust_env(scene: str, config_json: str, steps: int = 5000, seed: int = 0) -> float:
    """Env steps per second of one env in a Rust loop."""

def bench_rust_vec_env(
    scene: str,
    config_json: str,
    instances: int,
    steps: int = 200,
    threads: int | None = None,
    seed: int = 0,
) -> float:
    """Env steps per second of a `VecEnv` in a Rust loop."""

def frame_metrics(
    estimate: npt.NDArray[np.float32],
    truth: npt.NDArray[np.float32],
    *,
    lost_penalty_mm: float | None = None,
    success_threshold_mm: float = 200.0,
    pck_thresholds_mm: Sequence[float] = ...,
) -> dict[str, object]:
    """One frame's metrics."""

def evaluate_json(config_json: str) -> EvalResult:
    """Runs the sweep of an `EvalConfig` given as JSON."""

def evaluate_toml(text: str, source_name: str = "eval config") -> EvalResult:
    """Runs the sweep of an `EvalConfig` given as TOML text."""

def train(
    config_text: str,
    source_name: str,
    out: str,
    *,
    resume: bool = False,
    iterations: int | None = None,
    seed: int | None = None,
    on_iteration: Callable[[dict[str, float]], object] | None = None,
) -> str:
    """Trains (or continues) a run; returns its summary as JSON."""

def read_recording(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Reads and checks a recording with the Rust reader (`activepose_formats::recording`):
    `format`, `scene`, `command`, `world_json` and `episodes`, each a dict of numpy arrays
    stacked over its steps. Raises `ValueError` naming the file and the field."""
