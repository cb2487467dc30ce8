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


def test_hdf5_and_numpy_keypoints_convert_to_what_the_cli_reads(tmp_path: Path) -> None:
    """anipose's pose-2d HDF5 tables (DeepLabCut's, written here with pandas) and NumPy arrays
    convert, through `python -m activepose.rigs`, to CSVs that triangulate to exactly the points
    of the committed example's own CSVs."""
    pd = pytest.importorskip("pandas")
    pytest.importorskip("tables", reason="pandas.read_hdf needs PyTables")
    from activepose.rigs import to_csv

    example = ROOT / "examples/rig"
    h5_dir, npy_dir = tmp_path / "h5", tmp_path / "npy"
    h5_dir.mkdir()
    npy_dir.mkdir()
    joints = None
    for csv in sorted((example / "keypoints").glob("*.csv")):
        table = pd.read_csv(csv, header=[0, 1, 2], index_col=0)
        table.to_hdf(h5_dir / (csv.stem + ".h5"), key="df_with_missing", format="table")
        joints = list(dict.fromkeys(table.columns.get_level_values(1)))
        np.save(npy_dir / (csv.stem + ".npy"), table.to_numpy(dtype=float).reshape(len(table), len(joints), 3))
    outputs = {}
    for name, src, extra in [("h5", h5_dir, []), ("npy", npy_dir, ["--joints", ",".join(joints)])]:
        converted = tmp_path / f"{name}-csv"
        subprocess.run([sys.executable, "-m", "activepose.rigs", str(src), str(converted), *extra], check=True)
        out = tmp_path / f"{name}.csv"
        subprocess.run(
            [BIN, "triangulate", "--rig", str(example / "calibration.toml"), "--keypoints", str(converted), "--output", str(out)],
            check=True,
        )
        outputs[name] = out.read_text()
    reference = subprocess.run(
        [BIN, "triangulate", "--rig", str(example / "calibration.toml"), "--keypoints", str(example / "keypoints")],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    assert outputs["h5"] == reference
    assert outputs["npy"] == reference
    # An unnamed array's joints are numbered, for a --joints map to rename.
    unnamed = to_csv(npy_dir, tmp_path / "unnamed")
    assert unnamed[0].read_text().splitlines()[1].startswith("bodyparts,0,0,0,1,1,1")
    with pytest.raises(ValueError, match="6 joints, but 2 names"):
        to_csv(npy_dir, tmp_path / "bad", joints=["a", "b"])
