#!/usr/bin/env python3
"""Table 1 of the paper from one evaluation sweep: every method's MPJPE, success rate and PCK3D
(Blank, mean over the people counts), learned methods over their training seeds, with a 95 %
confidence interval of each method's difference to ours.

Usage: scripts/table1.py EVAL_DIR OURS [--resamples N] [--scene NAME] [--cameras N] [--by-team]

EVAL_DIR holds an `activepose eval` sweep's episodes.csv in which a learned method's policies
are named `<method> seed <K>` (one per training seed) and scripted methods by their own names.
OURS is the method the differences are taken to (e.g. "Ours (CTCR+WDL)").

A method's value for one seed is the mean over the people counts of that count's mean over
its episodes (the paper's "mean over 1..6 people"); the table gives the mean over seeds, the
standard deviation over seeds and their range. The interval of a difference is a stratified
bootstrap, as the rliable library draws it: each resample draws seeds with replacement for
each method and, inside each seed, episodes with replacement within each people count; the
difference of the two methods' resampled values, over N resamples (default 2000, seeded: the
same files give the same table), gives the 2.5 and 97.5 percentiles. Lower MPJPE is better,
so a negative MPJPE difference favours the method over ours.

--scene NAME keeps that scene's episodes only (default: the sweep holds one scene, Blank, as
Table 1's does) and names the files table1_NAME.md and .csv; --cameras N keeps the teams of N
cameras only (Figure 4's sweep holds several) and adds `_Ncams` to the names. --by-team makes
each method on each team its own row, `<method>, <N> cameras` for a formation of N and
`<method>, <topology>` for a fixed topology (the large-teams sweep mixes both; OURS is then
named with its team), and adds `_by_team` to the names.

Writes EVAL_DIR/table1.md and EVAL_DIR/table1.csv.
"""
import csv
import math
import random
import re
import sys
from collections import defaultdict

METRICS = [
    ("mpjpe_mm", "MPJPE (mm)", "{:.1f}"),
    ("success_rate_200mm", "success rate", "{:.3f}"),
    ("pck3d_150mm", "PCK3D (150 mm)", "{:.3f}"),
]
SEEDED = re.compile(r"^(?P<method>.+) seed (?P<seed>\d+)$")


def team_row_name(method, team):
    """`<method>, <N> cameras` for a formation of N, `<method>, <topology>` otherwise."""
    return f"{method}, {team} cameras" if team.isdigit() else f"{method}, {team}"


def load(eval_dir, scene=None, cameras=None, by_team=False):
    """method -> seed -> people count -> [episode rows] (of `scene` and teams of `cameras`
    only, when given; with `by_team`, each method's team is part of its name)."""
    methods = defaultdict(lambda: defaultdict(lambda: defaultdict(list)))
    order = []
    for row in csv.DictReader(open(f"{eval_dir}/episodes.csv")):
        if scene is not None and row["scene"] != scene:
            continue
        if cameras is not None and row["cameras"] != str(cameras):
            continue
        name = row["method"]
        match = SEEDED.match(name)
        method, seed = (match["method"], int(match["seed"])) if match else (name, None)
        if by_team:
            method = team_row_name(method, row["team"])
        if method not in order:
            order.append(method)
        methods[method][seed][int(row["humans"])].append(row)
    return methods, order


def finite_mean(values):
    values = [v for v in values if math.isfinite(v)]
    return sum(values) / len(values) if values else math.nan


def seed_value(per_count, key):
    """Mean over people counts of each count's mean over episodes."""
    return finite_mean(finite_mean(float(r[key]) for r in rows) for rows in per_count.values())


def method_value(seeds, key):
    return finite_mean(seed_value(per_count, key) for per_count in seeds.values())


def resample(seeds, rng):
    """One stratified bootstrap draw: seeds with replacement, episodes within each count."""
    keys = list(seeds)
    drawn = [seeds[rng.choice(keys)] for _ in keys]
    return {
        i: {count: [rng.choice(rows) for _ in rows] for count, rows in per_count.items()}
        for i, per_count in enumerate(drawn)
    }


def percentile(values, q):
    values = sorted(v for v in values if math.isfinite(v))
    if not values:
        return math.nan
    position = (len(values) - 1) * q
    lo, hi = math.floor(position), math.ceil(position)
    return values[lo] + (values[hi] - values[lo]) * (position - lo)


def main():
    args = sys.argv[1:]
    resamples = 2000
    if "--resamples" in args:
        i = args.index("--resamples")
        resamples = int(args[i + 1])
        del args[i : i + 2]
    scene = None
    if "--scene" in args:
        i = args.index("--scene")
        scene = args[i + 1]
        del args[i : i + 2]
    cameras = None
    if "--cameras" in args:
        i = args.index("--cameras")
        cameras = int(args[i + 1])
        del args[i : i + 2]
    by_team = "--by-team" in args
    if by_team:
        args.remove("--by-team")
    if len(args) != 2:
        sys.exit(__doc__)
    eval_dir, ours = args
    methods, order = load(eval_dir, scene, cameras, by_team)
    if not order:
        sys.exit(f"{eval_dir}/episodes.csv has no episode of scene `{scene}` with {cameras} cameras")
    name = (
        ("table1" if scene is None else f"table1_{scene}")
        + ("" if cameras is None else f"_{cameras}cams")
        + ("_by_team" if by_team else "")
    )
    if ours not in methods:
        sys.exit(f"{eval_dir}/episodes.csv has no method `{ours}` (methods: {', '.join(order)})")
    rng = random.Random(20261221)
    rows = []
    for method in order:
        seeds = methods[method]
        row = {"method": method, "seeds": len(seeds) if None not in seeds else 0}
        episodes = sum(len(r) for per_count in seeds.values() for r in per_count.values())
        row["episodes"] = episodes
        for key, _, _ in METRICS:
            per_seed = [seed_value(per_count, key) for per_count in seeds.values()]
            row[f"{key}_mean"] = finite_mean(per_seed)
            if len(per_seed) > 1:
                mean = row[f"{key}_mean"]
                row[f"{key}_seed_std"] = math.sqrt(sum((v - mean) ** 2 for v in per_seed) / (len(per_seed) - 1))
            else:
                row[f"{key}_seed_std"] = math.nan
            row[f"{key}_seed_min"], row[f"{key}_seed_max"] = min(per_seed), max(per_seed)
            if method == ours:
                row[f"{key}_diff_lo"] = row[f"{key}_diff_hi"] = math.nan
                continue
            diffs = []
            for _ in range(resamples):
                a = method_value(resample(seeds, rng), key)
                b = method_value(resample(methods[ours], rng), key)
                diffs.append(a - b)
            row[f"{key}_diff_lo"] = percentile(diffs, 0.025)
            row[f"{key}_diff_hi"] = percentile(diffs, 0.975)
        rows.append(row)

    fields = list(rows[0])
    with open(f"{eval_dir}/{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        for row in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})

    def cell(row, key, fmt):
        text = fmt.format(row[f"{key}_mean"])
        if row["seeds"] > 1:
            text += " ± " + fmt.format(row[f"{key}_seed_std"])
        return text

    def interval(row, key, fmt):
        if row["method"] == ours:
            return "(ours)"
        lo, hi = row[f"{key}_diff_lo"], row[f"{key}_diff_hi"]
        return f"[{fmt.format(lo)}, {fmt.format(hi)}]"

    lines = [
        f"{(scene or 'blank').replace('_', ' ').title()}{'' if cameras is None else f', {cameras} cameras'}, mean over the people counts; learned methods: mean ± standard deviation over training seeds "
        f"(scripted methods: one deterministic policy). Differences to `{ours}`: 95 % stratified bootstrap "
        f"interval ({resamples} resamples over seeds and episodes).",
        "",
        "| method | seeds | episodes | " + " | ".join(f"{title}" for _, title, _ in METRICS) + " | "
        + " | ".join(f"{title}: difference to ours" for _, title, _ in METRICS) + " |",
        "|---|---:|---:|" + "---:|" * (2 * len(METRICS)),
    ]
    for row in rows:
        lines.append(
            f"| {row['method']} | {row['seeds'] or '-'} | {row['episodes']} | "
            + " | ".join(cell(row, k, fmt) for k, _, fmt in METRICS)
            + " | "
            + " | ".join(interval(row, k, fmt) for k, _, fmt in METRICS)
            + " |"
        )
    open(f"{eval_dir}/{name}.md", "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
