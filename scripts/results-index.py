#!/usr/bin/env python3
"""Writes results/README.md: every table and figure under results/ with the command, config,
seeds, env steps, wall time and machine that made it, read from the files the commands left
(command.txt, config.toml, summary.json, .timings, choice.toml). Run by
scripts/reproduce-paper.sh; run it alone after any script that writes into results/.

Usage: scripts/results-index.py
"""
import json
import pathlib
import tomllib

ROOT = pathlib.Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"


def read(path):
    return path.read_text().strip() if path.exists() else ""


def figures(folder):
    return " ".join(f"[{p.stem}]({p.relative_to(RESULTS)})" for p in sorted(folder.glob("*.png")))


def sweep_seeds(config_path):
    config = tomllib.load(open(config_path, "rb"))
    seed, episodes = config.get("seed", 0), config.get("episodes", 1)
    return f"{seed}..{seed + episodes - 1}"


def paper_sweeps():
    """(name, README, eval folder, config) of every sweep scripts/reproduce-paper.sh made."""
    found = []
    for section, title in [
        ("table1", "Table 1"),
        ("figure4", "Figure 4"),
        ("scenes", "Scenes"),
        ("wdl_ablation", "WDL ablation"),
        ("ransac", "RANSAC"),
        ("robustness", "Robustness"),
        ("large_teams", "Large teams (exact against sampled CTCR, 8 cameras)"),
    ]:
        folder = RESULTS / section
        for config in sorted(folder.glob("**/eval*.toml")):
            eval_dir = config.parent / config.stem
            if (eval_dir / "command.txt").exists():
                label = config.parent.relative_to(folder).as_posix()
                name = title if label == "." else f"{title}: {label}"
                if config.stem != "eval":
                    name += f" ({config.stem.removeprefix('eval_')})"
                found.append((name, folder / "README.md", eval_dir, config))
    return found


def main():
    lines = [
        "# Results",
        "",
        "Every table and figure here, with what made it. Each folder also holds the command",
        "(`command.txt`) and the resolved config (`config.toml`) of its run; scripts/results-index.py",
        "writes this page from those files.",
        "",
        "## Evaluation sweeps of scripted methods (`scripts/run-baselines.sh`)",
        "",
        "| sweep | command | evaluation seeds | episodes of 500 steps | wall time (s) | tables | figures |",
        "|---|---|---|---:|---:|---|---|",
    ]
    timings = {}
    for line in read(RESULTS / "baselines/.timings").splitlines():
        name, episodes, seconds = line.split()
        timings[name] = (episodes, seconds)
    for folder in sorted(p for p in (RESULTS / "baselines").iterdir() if p.is_dir()):
        if not (folder / "command.txt").exists():
            continue
        episodes, seconds = timings.get(folder.name, ("", ""))
        lines.append(
            f"| {folder.name} | `{read(folder / 'command.txt')}` | {sweep_seeds(folder / 'config.toml')} | {episodes} | {seconds} | "
            f"[summary.md]({folder.relative_to(RESULTS)}/summary.md) | {figures(folder)} |"
        )
    for choice in sorted((RESULTS / "baselines").glob("tuned_rule_based*/choice.toml")):
        tuned = tomllib.load(open(choice, "rb"))
        folder = choice.parent.relative_to(RESULTS)
        version = "crowd_pose_" + folder.name.rsplit("-", 1)[1] if "-" in folder.name else "crowd_pose_v4"
        lines += [
            "",
            f"The tuned rule-based formation of {version} (`scripts/tune-rule-based.sh"
            f"{' --tag ' + folder.name.rsplit('-', 1)[1] if '-' in folder.name else ''}`, tuning seeds only): "
            f"{tuned['radius_m']} m from the target, {tuned['height_m']} m high; the grid is "
            f"[{folder.name}/grid.csv]({folder}/grid.csv).",
        ]
    lines += [
        "",
        "## Training runs (`scripts/run-training.sh NAME [--seed K] [--tag T]`)",
        "",
        "The env each run trained in: every run without a tag was made on crowd_pose_v4; the `-v5` runs",
        "on crowd_pose_v5 ([deployed_team](deployed_team/README.md), [v5_check](v5_check/README.md)); the",
        "`-v6` runs on crowd_pose_v6, the current env, on which every result is being re-made.",
        "",
        "| run | env | config | seed | env steps | finished | training time (min) | threads | machine | evaluation |",
        "|---|---|---|---:|---:|---|---:|---:|---|---|",
    ]
    for folder in sorted(p for p in (RESULTS / "train").iterdir() if (p / "summary.json").exists()):
        s = json.load(open(folder / "summary.json"))
        config = read(folder / "command.txt").split("--config ")[-1].split()[0]
        lines.append(
            f"| [{folder.name}]({folder.relative_to(RESULTS)}/README.md) | {s.get('env', 'crowd_pose_v4')} | `{config}` | {s['seed']} | {s['env_steps']:,} | "
            f"{'yes' if s['finished'] else 'no'} | {s['total_train_time_s'] / 60:.1f} | {s['threads']} | {s['machine']} | "
            f"[eval/summary.md]({folder.relative_to(RESULTS)}/eval/summary.md) |"
        )
    planesweep = RESULTS / "planesweep/summary.json"
    if planesweep.exists():
        s = json.load(open(planesweep))
        config = tomllib.load(open(RESULTS / "planesweep/config.toml", "rb"))
        lines += [
            "",
            "## PlaneSweepPose (`scripts/train-planesweep.sh`)",
            "",
            "| model | command | seed | epochs | training samples | held-out samples | training time (s) |",
            "|---|---|---:|---:|---:|---:|---:|",
            f"| [planesweep](planesweep/README.md) | `{s['command']}` | {config.get('seed', 0)} | {s['epochs']} | "
            f"{s['training_samples']:,} | {s['held_out_samples']:,} | {s['last']['wall_time_s']:.0f} |",
        ]
    sweeps = paper_sweeps()
    if sweeps:
        lines += [
            "",
            "## The paper's tables from trained policies (`scripts/reproduce-paper.sh`)",
            "",
            "Each learned policy is the final checkpoint of its run above (the runs' rows give their env",
            "steps, seeds and training time).",
            "",
            "| result | command | evaluation seeds | episodes of 500 steps | wall time | figures |",
            "|---|---|---|---:|---|---|",
        ]
        for name, readme, eval_dir, config in sweeps:
            episodes = max(len(read(eval_dir / "episodes.csv").splitlines()) - 1, 0)
            wall = read(eval_dir / "wall_time.txt") or "not recorded"
            lines.append(
                f"| [{name}]({readme.relative_to(RESULTS)}) | `{read(eval_dir / 'command.txt')}` | "
                f"{sweep_seeds(config)} | {episodes} | {wall} | {figures(eval_dir)} |"
            )
        if (RESULTS / "table1/learning_curves.png").exists():
            lines += ["", "Learning curves over seeds: [learning_curves.png](table1/learning_curves.png)."]
    (RESULTS / "README.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {RESULTS / 'README.md'}")


if __name__ == "__main__":
    main()
