"""A real rig's 2D keypoints in the files `activepose triangulate/ctcr/place --rig` read.

The command-line tool reads DeepLabCut's CSV and a plain `frame,joint,x,y[,score]` CSV
(docs/real-rigs.md). Two more layouts are common where rigs are run from Python, and need
Python's libraries to read:

- **DeepLabCut's HDF5** (`.h5`), which anipose's `pose-2d` folders hold: a pandas table with
  the column levels `scorer`, `bodyparts`, `coords` (`x`, `y`, `likelihood`). Read with
  `pandas.read_hdf` (which needs PyTables, `pip install tables`); a multi-animal table (an
  `individuals` level) is refused.
- **NumPy arrays** (`.npy`), as MediaPipe or a custom detector's scripts save them: shape
  `(frames, joints, 2)` (`x, y`) or `(frames, joints, 3)` (`x, y, score`), NaN for a joint not
  detected. An array has no joint names: pass them (`joints=`), or they are `0`, `1`, ...,
  which a `--joints` map can rename (`0 = "left_shoulder"`).

`to_csv(src, dst)` writes every such file of `src` as DeepLabCut's CSV in `dst`, under the
same name with `.csv`, so that `--keypoints dst` reads it; CSV files already in `src` are
copied. From the shell: `python -m activepose.rigs SRC DST [--joints a,b,...]`.
"""

from __future__ import annotations

import argparse
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["to_csv", "deeplabcut_csv"]


def deeplabcut_csv(joints: Sequence[str], frames: np.ndarray, scorer: str = "converted") -> str:
    """`frames` (shape `(frames, joints, 3)`: x, y, score; NaN where not detected) as
    DeepLabCut's single-animal CSV with the body parts `joints`."""
    frames = np.asarray(frames, dtype=float)
    if frames.ndim != 3 or frames.shape[1] != len(joints) or frames.shape[2] != 3:
        raise ValueError(f"expected an array of shape (frames, {len(joints)}, 3), got {frames.shape}")
    lines = [
        ",".join(["scorer"] + [scorer] * (3 * len(joints))),
        ",".join(["bodyparts"] + [j for j in joints for _ in range(3)]),
        ",".join(["coords"] + ["x", "y", "likelihood"] * len(joints)),
    ]
    for f, frame in enumerate(frames):
        cells = [str(f)]
        for x, y, score in frame:
            cells += ["NaN"] * 3 if np.isnan(x) or np.isnan(y) else [repr(float(x)), repr(float(y)), repr(float(score))]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def _from_h5(path: Path) -> tuple[list[str], np.ndarray]:
    import pandas as pd

    table = pd.read_hdf(path)
    levels = list(table.columns.names)
    if "individuals" in levels:
        raise ValueError(f"{path}: a multi-animal DeepLabCut table (an `individuals` column level); export one individual")
    if levels[-2:] != ["bodyparts", "coords"]:
        raise ValueError(f"{path}: expected DeepLabCut's column levels (scorer, bodyparts, coords), got {levels}")
    joints = list(dict.fromkeys(table.columns.get_level_values("bodyparts")))
    frames = np.full((len(table), len(joints), 3), np.nan)
    for j, joint in enumerate(joints):
        part = table.xs(joint, axis=1, level="bodyparts")
        coords = list(part.columns.get_level_values("coords"))
        for k, name in enumerate(["x", "y", "likelihood"]):
            if name not in coords:
                raise ValueError(f"{path}: body part `{joint}` has no `{name}` column (it has {coords})")
            frames[:, j, k] = part.xs(name, axis=1, level="coords").to_numpy(dtype=float)[:, 0]
    return joints, frames


def _from_npy(path: Path, joints: Sequence[str] | None) -> tuple[list[str], np.ndarray]:
    array = np.load(path)
    if array.ndim != 3 or array.shape[2] not in (2, 3):
        raise ValueError(f"{path}: expected shape (frames, joints, 2 or 3), got {array.shape}")
    names = list(joints) if joints is not None else [str(j) for j in range(array.shape[1])]
    if len(names) != array.shape[1]:
        raise ValueError(f"{path}: {array.shape[1]} joints, but {len(names)} names were given")
    frames = np.full((array.shape[0], array.shape[1], 3), np.nan)
    frames[:, :, :2] = array[:, :, :2]
    frames[:, :, 2] = array[:, :, 2] if array.shape[2] == 3 else 1.0
    return names, frames


def to_csv(src: str | Path, dst: str | Path, joints: Sequence[str] | None = None) -> list[Path]:
    """Writes every `.h5` and `.npy` keypoint file of `src` as DeepLabCut's CSV in `dst` (made
    if missing) and copies its `.csv` files; returns the files written. `joints` names a
    NumPy array's joints (default `0`, `1`, ...)."""
    src, dst = Path(src), Path(dst)
    files = sorted(p for p in src.iterdir() if p.suffix in (".h5", ".npy", ".csv"))
    if not files:
        raise ValueError(f"{src}: no .h5, .npy or .csv keypoint files")
    dst.mkdir(parents=True, exist_ok=True)
    written = []
    for path in files:
        out = dst / (path.stem + ".csv")
        if path.suffix == ".csv":
            shutil.copyfile(path, out)
        else:
            names, frames = _from_h5(path) if path.suffix == ".h5" else _from_npy(path, joints)
            out.write_text(deeplabcut_csv(names, frames))
        written.append(out)
    return written


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m activepose.rigs", description=__doc__.split("\n\n")[0])
    parser.add_argument("src", help="folder of .h5 / .npy / .csv keypoint files (e.g. anipose's pose-2d)")
    parser.add_argument("dst", help="folder for the CSV files (--keypoints of activepose)")
    parser.add_argument("--joints", help="comma-separated joint names of the NumPy arrays")
    args = parser.parse_args(argv)
    for path in to_csv(args.src, args.dst, args.joints.split(",") if args.joints else None):
        print(path)


if __name__ == "__main__":
    main()
