#!/usr/bin/env python3
"""The safety of every method of one or more evaluation sweeps, as a Markdown table: per method
and sweep, the mean over episodes of each episode's closest camera-to-person approach (m), the
smallest of them, and the share of steps in which some camera came within 0.5 m of a person
(from the sweep's histograms.csv, whose safety bins are 0.25 m wide). Learned methods named
`<method> seed <K>` are pooled over their seeds.

Usage: scripts/safety-table.py EVAL_DIR [EVAL_DIR ...]
"""
import csv
import re
import sys
from collections import defaultdict

SEEDED = re.compile(r"^(?P<method>.+) seed \d+$")


def method_of(name):
    match = SEEDED.match(name)
    return match["method"] if match else name


def sweep_safety(eval_dir):
    closest = defaultdict(list)
    for row in csv.DictReader(open(f"{eval_dir}/episodes.csv")):
        closest[method_of(row["method"])].append(float(row["min_camera_human_distance_m"]))
    near, total = defaultdict(int), defaultdict(int)
    for row in csv.DictReader(open(f"{eval_dir}/histograms.csv")):
        if row["metric"] != "min_camera_human_distance_m":
            continue
        method, count = method_of(row["method"]), int(row["count"])
        total[method] += count
        if float(row["bin_high"]) <= 0.5:
            near[method] += count
    return {
        m: (sum(v) / len(v), min(v), near[m] / total[m] if total[m] else float("nan"))
        for m, v in closest.items()
    }


def main():
    dirs = sys.argv[1:]
    if not dirs:
        sys.exit(__doc__)
    sweeps = [sweep_safety(d) for d in dirs]
    methods = list(dict.fromkeys(m for s in sweeps for m in s))
    header = "| method | " + " | ".join(
        f"`{d}`: mean closest (m) | smallest (m) | steps within 0.5 m" for d in dirs
    ) + " |"
    print(header)
    print("|---|" + "---:|---:|---:|" * len(dirs))
    for m in methods:
        cells = []
        for s in sweeps:
            mean, smallest, share = s.get(m, (float("nan"),) * 3)
            cells.append(f"{mean:.2f} | {smallest:.2f} | {100 * share:.1f} %")
        print(f"| {m} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
