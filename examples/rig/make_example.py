#!/usr/bin/env python3
"""A synthetic rig in anipose's format, with aniposelib 0.8's own triangulation of it.

Writes into OUT (default: this folder):
- calibration.toml: 4 cameras (1280 x 720, OpenCV distortion), written by aniposelib's
  CameraGroup.dump, units millimetres;
- keypoints/vid-cam<NAME>.csv: each camera's 2D keypoints as DeepLabCut's CSV (6 joints, 40
  frames): the true points projected with distortion, 1.5 px of noise, about 10 % missing and
  a few outliers of 60 px;
- truth.csv: the true 3D points (frame, joint, x, y, z);
- reference_triangulate.csv, reference_ransac.csv: aniposelib's CameraGroup.triangulate and
  triangulate_ransac (min_cams 2) of the same keypoints, with its reprojection errors
  (reprojection_error(..., mean=True)) and the number of cameras used, in anipose's pose-3d
  columns ({joint}_x, _y, _z, _error, _ncams, ..., fnum).

`activepose triangulate --rig OUT/calibration.toml --keypoints OUT/keypoints [--ransac]` gives
the same numbers (python/tests/test_rigs.py, crates/cli/tests/it/rig.rs).

Usage: python examples/rig/make_example.py [OUT] [--seed 0]   (needs aniposelib==0.8.0)
"""
from __future__ import annotations

import argparse
import os
import pathlib

import numpy as np
from aniposelib.cameras import Camera, CameraGroup

JOINTS = ["nose", "neck", "left_wrist", "right_wrist", "left_ankle", "right_ankle"]


def rig(rng: np.random.Generator) -> CameraGroup:
    """Four cameras 2.5-3 m from the origin at 90 degrees to each other, looking at it."""
    cameras = []
    for k, name in enumerate("ABCD"):
        angle = np.pi / 2 * k + rng.uniform(-0.2, 0.2)
        distance = rng.uniform(2500.0, 3000.0)
        centre = np.array([distance * np.cos(angle), distance * np.sin(angle), rng.uniform(800.0, 1500.0)])
        forward = -centre / np.linalg.norm(centre)
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        down = np.cross(forward, right)
        rotation = np.stack([right, down, forward])  # rows: camera axes in the world
        import cv2

        rvec = cv2.Rodrigues(rotation)[0].ravel()
        tvec = -rotation @ centre
        f = rng.uniform(900.0, 1100.0)
        matrix = [[f, 0.0, 640.0 + rng.uniform(-8, 8)], [0.0, f * rng.uniform(0.99, 1.01), 360.0 + rng.uniform(-8, 8)], [0.0, 0.0, 1.0]]
        dist = [rng.uniform(-0.35, -0.1), rng.uniform(0.0, 0.15), rng.uniform(-2e-3, 2e-3), rng.uniform(-2e-3, 2e-3), rng.uniform(-0.03, 0.0)]
        cameras.append(Camera(matrix=matrix, dist=dist, size=[1280, 720], rvec=rvec, tvec=tvec, name=name))
    return CameraGroup(cameras)


def pose_3d_csv(path: pathlib.Path, points: np.ndarray, errors: np.ndarray, ncams: np.ndarray) -> None:
    """points (frames, joints, 3), errors and ncams (frames, joints) in anipose's columns."""
    header = []
    for joint in JOINTS:
        header += [f"{joint}_x", f"{joint}_y", f"{joint}_z", f"{joint}_error", f"{joint}_ncams"]
    lines = [",".join(header + ["fnum"])]
    for f in range(points.shape[0]):
        cells = []
        for j in range(points.shape[1]):
            p = points[f, j]
            if np.isnan(p).any():
                cells += ["NaN", "NaN", "NaN", "NaN", "0"]
            else:
                cells += [repr(float(p[0])), repr(float(p[1])), repr(float(p[2])), repr(float(errors[f, j])), str(int(ncams[f, j]))]
        lines.append(",".join(cells + [str(f)]))
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("out", nargs="?", default=os.path.dirname(os.path.abspath(__file__)))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--frames", type=int, default=40)
    args = parser.parse_args()
    out = pathlib.Path(args.out)
    (out / "keypoints").mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    group = rig(rng)
    group.dump(str(out / "calibration.toml"))
    frames, joints = args.frames, len(JOINTS)
    walk = np.cumsum(rng.normal(0.0, 15.0, size=(frames, 1, 3)), axis=0)
    truth = walk + rng.uniform(-300.0, 300.0, size=(1, joints, 3)) + np.array([0.0, 0.0, 900.0])
    projected = group.project(truth.reshape(-1, 3))  # (cameras, frames * joints, 2)
    detected = projected + rng.normal(0.0, 1.5, size=projected.shape)
    missing = rng.random(detected.shape[:2]) < 0.1
    detected[missing] = np.nan
    outliers = (rng.random(detected.shape[:2]) < 0.04) & ~missing
    detected[outliers] += 60.0
    scorer = "DLC_synthetic"
    for c, camera in enumerate(group.cameras):
        rows = [
            ",".join(["scorer"] + [scorer] * 3 * joints),
            ",".join(["bodyparts"] + [j for j in JOINTS for _ in range(3)]),
            ",".join(["coords"] + ["x", "y", "likelihood"] * joints),
        ]
        track = detected[c].reshape(frames, joints, 2)
        for f in range(frames):
            cells = [str(f)]
            for j in range(joints):
                x, y = track[f, j]
                cells += ["NaN", "NaN", "NaN"] if np.isnan(x) else [repr(float(x)), repr(float(y)), "0.9"]
            rows.append(",".join(cells))
        (out / "keypoints" / f"vid-cam{camera.get_name()}.csv").write_text("\n".join(rows) + "\n")
    with open(out / "truth.csv", "w") as f:
        f.write("frame,joint,x,y,z\n")
        for fr in range(frames):
            for j, joint in enumerate(JOINTS):
                x, y, z = truth[fr, j]
                f.write(f"{fr},{joint},{x!r},{y!r},{z!r}\n")
    plain = group.triangulate(detected, undistort=True)
    plain_errors = group.reprojection_error(plain, detected, mean=True)
    seen = (~np.isnan(detected[:, :, 0])).sum(axis=0)
    plain_ncams = np.where(np.isnan(plain[:, 0]), 0, seen)
    pose_3d_csv(out / "reference_triangulate.csv", plain.reshape(frames, joints, 3), plain_errors.reshape(frames, joints), plain_ncams.reshape(frames, joints))
    ransac, picked, _, ransac_errors = group.triangulate_ransac(detected, undistort=True, min_cams=2)
    ransac_ncams = picked[:, :, 0].sum(axis=0)
    pose_3d_csv(out / "reference_ransac.csv", ransac.reshape(frames, joints, 3), ransac_errors.reshape(frames, joints), ransac_ncams.reshape(frames, joints))


if __name__ == "__main__":
    main()
