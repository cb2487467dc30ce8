"""The Rust trainer from Python: `activepose.train` runs what `activepose train` runs (MAPPO
with CTCR and the WDL losses, checkpointed and resumable), the GIL released.

```python
import activepose

summary = activepose.train("configs/train/ctcr_wdl_3cams.toml", "runs/ctcr_wdl_3cams")
# stopped (Ctrl-C)? go on from the last checkpoint:
summary = activepose.train("configs/train/ctcr_wdl_3cams.toml", "runs/ctcr_wdl_3cams", resume=True)
policy = activepose.LearnedPolicy("runs/ctcr_wdl_3cams")
```
"""

from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path
from typing import Any, Callable

from . import _activepose

#: The env steps of a config that does not set `total_env_steps` (the paper's 700k).
DEFAULT_TOTAL_ENV_STEPS = 700_000


def _config_text(config: str | os.PathLike[str]) -> tuple[str, str]:
    """The TOML text of `config` (a path to a file, or TOML text) and the name messages use."""
    if isinstance(config, os.PathLike) or (isinstance(config, str) and "\n" not in config and Path(config).is_file()):
        path = Path(config)
        return path.read_text(), str(path)
    if isinstance(config, str):
        return config, "train config"
    raise TypeError(f"config must be a TOML path or TOML text, not {type(config).__name__}")


def train(
    config: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    resume: bool = False,
    iterations: int | None = None,
    seed: int | None = None,
    progress: bool = True,
    callback: Callable[[dict[str, float]], Any] | None = None,
) -> dict[str, Any]:
    """Trains the run of `config` (a path to a TOML file like those in `configs/train/`, or
    TOML text) into the folder `out`, or continues the run there with `resume=True`, and
    returns its `summary.json` (env steps, iterations, `finished`, seed, wall time, machine,
    the trainer's commit, the last iterations' MPJPE and success rate).

    `iterations` stops after that many iterations of this call (checkpointed); `seed` replaces
    the config's. `callback(row)` gets every iteration's metrics row (the columns of
    `metrics.csv`: `iteration`, `global_step`, `pose/mpjpe_mm`, `charts/...`, `losses/...`). `progress` shows a
    tqdm bar over the env steps when tqdm is installed. A Ctrl-C, or an exception from
    `callback`, stops the run after the iteration under way, with a checkpoint, and is raised:
    the run continues from there with `resume=True`, bit for bit as if never stopped.

    Raises `TrainError` for a bad config, an `out` that already holds a run (without
    `resume`), a torn or mismatched checkpoint or a non-finite loss.
    """
    text, source = _config_text(config)
    bar = None
    if progress:
        try:
            from tqdm.auto import tqdm
        except ImportError:
            tqdm = None
        if tqdm is not None:
            try:
                total = tomllib.loads(text).get("total_env_steps", DEFAULT_TOTAL_ENV_STEPS)
            except tomllib.TOMLDecodeError:
                total = None  # the trainer names the problem
            bar = tqdm(total=total, unit="step", desc=Path(out).name)

    def on_iteration(row: dict[str, float]) -> None:
        if bar is not None:
            bar.n = int(row["global_step"])
            bar.set_postfix(mpjpe_mm=f"{row['pose/mpjpe_mm']:.1f}", refresh=False)
            bar.refresh()
        if callback is not None:
            callback(row)

    try:
        summary = _activepose.train(
            text,
            source,
            os.fspath(out),
            resume=resume,
            iterations=iterations,
            seed=seed,
            on_iteration=on_iteration,
        )
    finally:
        if bar is not None:
            bar.close()
    return json.loads(summary)
