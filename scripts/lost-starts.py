#!/usr/bin/env python3
"""Which evaluation starts a learned policy never recovers from, and what it sees there.

Flies each run's final policy (`RUN/checkpoint`, in the env version it was trained on, or with
`--env-version` in another that observes the same: a crowd_pose_v5 policy in crowd_pose_v6) with
`activepose simulate` over evaluation seeds (Blank, the run's team size, one person: the seeds
the WDL ablation loses are lost at every crowd size) and reads each episode's recording. A
scripted method is named `POLICY:CAMERAS[:ENV]` instead of a run folder (`rule-based:2`, in
crowd-pose-v6 unless ENV says `crowd-pose-v5` or `crowd-pose-v4`).

- `seen at start`: how many cameras detect the target (ReID label 0) at the first step;
- `first 2-view step`: the first step at which two or more cameras detect it (a triangulation
  needs two), `-` when that never happens;
- `reconstructed`: the share of steps whose team estimate holds a joint (an episode with 0 is
  lost whole);
- `last 100 steps`: how far the cameras moved over the episode's last 100 steps (metres, the
  largest over cameras) and how many distinct joint actions they chose there; a camera parked
  against the box picks the same move again and again and goes nowhere. The summary counts an
  episode as ending parked when no camera moved 0.3 m (one move of the default drone) there.

Usage: scripts/lost-starts.py RUN_DIR|POLICY:CAMERAS[:ENV]... [--seeds 0-9] [--steps 500]
       [--env-version ENV] [--bin PATH] > table.md
The markdown goes to standard output; every episode is made by the printed command.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path


def camera_centre(camera: dict) -> tuple[float, float, float]:
    """The optical centre `-R^T t` of a recorded camera (`x_cam = R x_world + t`), metres."""
    r, t = camera["R"], camera["t"]
    return tuple(-sum(r[k][i] * t[k] for k in range(3)) for i in range(3))


def team_size(run: Path) -> int:
    """The cameras a run trained with (its resolved `config.toml`, `[env.world] cameras`)."""
    config = tomllib.loads((run / "config.toml").read_text())
    return int(config["env"]["world"]["cameras"])


def episode_facts(recording: dict) -> dict:
    """The columns of one episode from its recording (see the module docs)."""
    steps = recording["episodes"][0]["steps"]

    def viewers(step: dict) -> int:
        return sum(any(d["identity"] == 0 for d in dets) for dets in step["detections"])

    two_view = next((s["step"] for s in steps if viewers(s) >= 2), None)
    reconstructed = sum(any(j is not None for j in s["target_estimate"]) for s in steps)
    tail = steps[-100:]
    start = [camera_centre(c) for c in tail[0]["cameras"]]
    end = [camera_centre(c) for c in tail[-1]["cameras"]]
    moved = max(sum((a - b) ** 2 for a, b in zip(p, q)) ** 0.5 for p, q in zip(start, end))
    actions = {json.dumps(s["actions"]) for s in tail}
    return {
        "seen_at_start": viewers(steps[0]),
        "first_two_view": two_view,
        "reconstructed": reconstructed / len(steps),
        "moved_m": moved,
        "distinct_actions": len(actions),
    }


def flown(entry: str, env_version: str | None) -> tuple[str, list[str]]:
    """A run folder or a scripted method: its name in the tables and its `simulate` flags (a
    run in `env_version` when given, else in its own)."""
    run = Path(entry)
    if run.is_dir():
        if not (run / "checkpoint").is_dir():
            raise SystemExit(f"error: {run}: no checkpoint/ folder (a finished run's final policy)")
        flags = ["--cams", str(team_size(run)), "--policy", str(run / "checkpoint")]
        return run.name, flags + (["--env-version", env_version] if env_version else [])
    parts = entry.split(":")
    if len(parts) not in (2, 3) or not parts[1].isdigit():
        raise SystemExit(f"error: {entry}: neither a run folder nor POLICY:CAMERAS[:ENV]")
    env = parts[2] if len(parts) == 3 else "crowd-pose-v6"
    return entry, ["--cams", parts[1], "--policy", parts[0], "--env-version", env]


def print_summary(rows: list[tuple[str, int, dict]], envs: dict[str, str]) -> None:
    """One line per run: its lost episodes, what their cameras saw at the start, and whether
    they ended parked (moved less than one move of the default drone, 0.3 m, over the last 100
    steps)."""
    print("| run | env | lost episodes (seeds) | lost with at most one camera seeing the target at the start | lost episodes ending parked | recovered from at most one camera at the start |")
    print("|---|---|---|---:|---:|---:|")
    for name in dict.fromkeys(r[0] for r in rows):
        mine = [(seed, f) for n, seed, f in rows if n == name]
        lost = [(seed, f) for seed, f in mine if f["reconstructed"] == 0.0]
        few = [f for _, f in lost if f["seen_at_start"] <= 1]
        parked = [f for _, f in lost if f["moved_m"] < 0.3]
        recovered = [f for _, f in mine if f["reconstructed"] > 0.0 and f["seen_at_start"] <= 1]
        seeds = ", ".join(str(seed) for seed, _ in lost) or "none"
        print(f"| {name} | {envs[name]} | {len(lost)} of {len(mine)} ({seeds}) | {len(few)} of {len(lost)} | {len(parked)} of {len(lost)} | {len(recovered)} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "runs", nargs="+", help="run folders (results/train/NAME) or scripted POLICY:CAMERAS[:ENV]"
    )
    parser.add_argument("--seeds", default="0-9", help="evaluation seeds, FIRST-LAST")
    parser.add_argument("--steps", type=int, default=500, help="steps per episode")
    parser.add_argument(
        "--env-version",
        help="fly every run in this env version (crowd-pose-v5 or crowd-pose-v6: the same "
        "observation) instead of its own",
    )
    parser.add_argument(
        "--bin",
        default=os.environ.get("ACTIVEPOSE_BIN", "target/release/activepose"),
        help="the activepose binary (default: $ACTIVEPOSE_BIN, else target/release/activepose)",
    )
    args = parser.parse_args()
    first, last = (int(x) for x in args.seeds.split("-"))
    print("# The starts a policy never recovers from")
    print()
    print(
        "Each run's final policy flown in Blank with its own team and one person"
        + (f", in {args.env_version}," if args.env_version else "")
        + " over evaluation "
        f"seeds {args.seeds} ({args.steps} steps). An episode is lost when no step reconstructs a "
        "joint of the target; \"seen at start\" counts the cameras detecting the target at the "
        "first step (triangulation needs two); an episode ends parked when no camera moved 0.3 m "
        "(one move of the default drone) over its last 100 steps."
    )
    print()
    rows, envs = [], {}
    with tempfile.TemporaryDirectory() as scratch:
        for entry in args.runs:
            name, flags = flown(entry, args.env_version)
            for seed in range(first, last + 1):
                path = Path(scratch) / "episode.json"
                command = [
                    args.bin, "simulate", *flags, "--humans", "1", "--episodes", "1",
                    "--steps", str(args.steps), "--seed", str(seed), "--record", str(path), "--json",
                ]
                report = subprocess.run(command, check=True, capture_output=True, text=True).stdout
                envs[name] = json.loads(report).get("env", "crowd_pose_v4")
                rows.append((name, seed, episode_facts(json.loads(path.read_text()))))
    print_summary(rows, envs)
    print()
    print("| run | seed | seen at start | first 2-view step | reconstructed | moved in last 100 steps (m) | distinct actions in last 100 steps |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, seed, facts in rows:
        two_view = facts["first_two_view"] if facts["first_two_view"] is not None else "-"
        print(
            f"| {name} | {seed} | {facts['seen_at_start']} | {two_view} "
            f"| {facts['reconstructed']:.3f} | {facts['moved_m']:.2f} | {facts['distinct_actions']} |"
        )
    print()
    env_flag = f" --env-version {args.env_version}" if args.env_version else ""
    print(
        f"Made by `scripts/lost-starts.py {' '.join(str(r) for r in args.runs)} --seeds {args.seeds} "
        f"--steps {args.steps}{env_flag}`: `activepose simulate --cams N --humans 1 --policy "
        f"RUN/checkpoint --episodes 1 --steps {args.steps} --seed S --record ... --json{env_flag}` "
        f"per run and seed (a "
        f"scripted method: `--policy POLICY --env-version ENV`)."
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
