"""Keyword arguments to the Rust configs: `EnvConfig` and `ResetOptions` as JSON.

The Rust side parses the JSON with `deny_unknown_fields`, so a misspelt option is an error
that names the field and lists the known ones (`ConfigError`), never silently ignored.
"""

from __future__ import annotations

import json
import secrets
import warnings
from functools import lru_cache
from typing import Any, Mapping

import numpy as np

from . import _activepose
from ._activepose import ConfigError

#: The keys `reset(options=...)` understands (Rust: `activepose_env::ResetOptions`).
RESET_OPTION_KEYS = ("humans", "placement")


@lru_cache(maxsize=1)
def _defaults() -> str:
    return _activepose.default_env_config_json()


def default_env_config() -> dict[str, Any]:
    """The default `EnvConfig` (the paper's settings), every field, as a new dict."""
    return json.loads(_defaults())


@lru_cache(maxsize=1)
def _world_keys() -> frozenset[str]:
    # `reward` is the env's reward choice at the top level; the world's reward settings
    # (`RewardConfig`) go through `world={"reward": {...}}`.
    return frozenset(default_env_config()["world"]) - {"cameras", "humans", "reward"}


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a config value")


def dumps(value: Any) -> str:
    """JSON for the Rust side (numpy scalars and arrays become numbers and lists)."""
    return json.dumps(value, default=_json_default, allow_nan=False)


def env_config(cams: int, humans: int, reward: str, options: Mapping[str, Any]) -> dict[str, Any]:
    """An `EnvConfig` as a dict from the keyword arguments of `parallel_env` and friends.

    World fields (`placement`, `action_space`, `topology`, `aim`, `formation_scale`, `dt_s`,
    `drone`, `motion`, `comms`, `crowd`, `detector`, `triangulation`, `shapley`) may be given
    directly or inside `world={...}`; the other keys (`max_episode_steps`, `action_masking`,
    `max_cameras`, `lost_patience`, `shaped`, ...) are the env's own fields.
    """
    opts = dict(options)
    world = dict(opts.pop("world", None) or {})
    for key in ("cameras", "humans"):
        if key in world:
            raise ConfigError(f"env config: give cams= and humans=, not world.{key}")
    world["cameras"] = cams
    world["humans"] = humans
    for key in sorted(_world_keys() & opts.keys()):
        world[key] = opts.pop(key)
    config: dict[str, Any] = {"world": world, "reward": reward}
    # Anything left is a top-level field, or a mistake that the Rust parser names.
    config.update(opts)
    return config


def construction_seed(seed: int | None) -> int:
    """The seed an env is built with: the given one, or a random one (Gymnasium's habit:
    an env that was never seeded gives different episodes on every run)."""
    if seed is None:
        return secrets.randbits(63)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an integer, got {type(seed).__name__} {seed!r}")
    if not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed must be in 0..2**64, got {seed}")
    return int(seed)


def reset_seed(seed: int | None) -> int | None:
    """A reset seed checked for the Rust side's `u64`."""
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an integer, got {type(seed).__name__} {seed!r}")
    if not 0 <= int(seed) < 2**64:
        raise ValueError(f"seed must be in 0..2**64, got {seed}")
    return int(seed)


def reset_options_json(options: Mapping[str, Any] | None) -> str | None:
    """`ResetOptions` as JSON from Gymnasium-style `options`.

    `humans` (1..=7) and `placement` (`"fixed"` or `"random"`) apply to the episode the reset
    starts. Other keys are ignored with a warning: `pettingzoo.test.parallel_api_test` passes
    `{"options": 1}` to check that reset accepts options at all.
    """
    if not options:
        return None
    known = {k: options[k] for k in RESET_OPTION_KEYS if k in options and options[k] is not None}
    unknown = sorted(str(k) for k in options if k not in RESET_OPTION_KEYS)
    if unknown:
        warnings.warn(
            f"reset options {unknown} are not used by crowd_pose_v6 (known: {', '.join(RESET_OPTION_KEYS)})",
            stacklevel=3,
        )
    return dumps(known) if known else None


def build_env(
    scene: str,
    cams: int,
    humans: int,
    reward: str,
    options: Mapping[str, Any],
    render_mode: str | None,
    seed: int | None,
) -> tuple[dict[str, Any], _activepose.Env]:
    """The config of the arguments and the Rust env built from it in `scene`, for the
    PettingZoo and Gymnasium views; a render mode is refused first (the envs draw nothing)."""
    if render_mode is not None:
        raise ValueError(f"render_mode {render_mode!r} is not supported; render modes: none")
    config = env_config(cams, humans, reward, options)
    return config, _activepose.Env(scene, dumps(config), construction_seed(seed))
