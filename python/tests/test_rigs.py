"""`activepose triangulate --rig` against aniposelib 0.8 itself: synthetic rigs in anipose's
format (4 cameras with OpenCV distortion, noise, missing and outlying detections) made by
examples/rig/make_example.py with three seeds, triangulated by aniposelib's
`CameraGroup.triangulate` and `triangulate_ransac` and by the CLI, agree to 1e-6 relative
(points; mean reprojection errors to 1e-6 relative or 1e-6 px) with the same cameras used. Skipped without aniposelib
(`pip install -r python/requirements-rigs.txt`) or without `ACTIVEPOSE_BIN`."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("aniposelib", reason="needs aniposelib (pip install -r python/requirements-rigs.txt)")
BIN = os.environ.get("ACTIVEPOSE_BIN", "")
pytestmark = pytest.mark.skipif(not os.path.isfile(BIN), reason="set ACTIVEPOSE_BIN to an activepose binary")
ROOT = Path(__file__).resolve().parents[2]


def read(path: Path) -> tuple[list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    return lines[0].split(","), np.array([[float(c) for c in line.split(",")] for line in lines[1:]])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_cli_triangulates_anipose_rigs_as_aniposelib_does(tmp_path: Path, seed: int) -> None:
    subprocess.run([sys.executable, str(ROOT / "examples/rig/make_example.py"), str(tmp_path), "--seed", str(seed)], check=True)
    for flags, reference in [([], "reference_triangulate.csv"), (["--ransac"], "reference_ransac.csv")]:
        out = tmp_path / f"ours{len(flags)}.csv"
        subprocess.run(
            [BIN, "triangulate", "--rig", str(tmp_path / "calibration.toml"), "--keypoints", str(tmp_path / "keypoints"), "--output", str(out), *flags],
            check=True,
        )
        (ours_header, ours), (ref_header, ref) = read(out), read(tmp_path / reference)
        assert ours_header == ref_header
        points = lambda a: a[:, :-1].reshape(len(a), -1, 5)  # noqa: E731
        a, b = points(ours), points(ref)
        assert (np.isnan(a[..., 0]) == np.isnan(b[..., 0])).all()
        np.testing.assert_array_equal(a[..., 4], b[..., 4])
        seen = ~np.isnan(b[..., 0])
        assert seen.sum() > 150
        gap = np.linalg.norm(a[..., :3] - b[..., :3], axis=-1)[seen]
        assert (gap <= 1e-6 * np.linalg.norm(b[..., :3], axis=-1)[seen]).all(), gap.max()
        # A 2-camera subset's error is tiny (hundredths of a pixel), so relative precision is
        # worse there: 1e-6 relative or 1e-6 px.
        np.testing.assert_allclose(a[..., 3][seen], b[..., 3][seen], rtol=1e-6, atol=1e-6)
