#!/usr/bin/env python3
"""The paper's safety and robustness table from one evaluation sweep per setting: for each
setting (EMA smoothing, action noise, both, obstacle-collision avoidance, action masking) and
method, the MPJPE and success rate (mean over the people counts of each count's mean over
episodes, as Table 1), the MPJPE's change against the first setting (the plain one), the mean
and smallest closest approach of an episode to anyone, and how many steps (and what share) had
a camera within 0.5 m of a person, as Markdown on standard output. Learned methods named
`<method> seed <K>` are pooled over their seeds.

Usage: scripts/robustness-table.py NAME=EVAL_DIR [NAME=EVAL_DIR ...]
  The first NAME is the reference setting.
"""
import csv
import importlib.util
import math
import pathlib
import sys
from collections import defaultdict

HERE = pathlib.Path(__file__).resolve().parent


def load_script(name):
    spec = importlib.util.spec_from_file_location(name.replace("-", "_"), HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


safety = load_script("safety-table")


def accuracy(eval_dir):
    """method -> (MPJPE, success rate), each the mean over people counts of the count's mean."""
    per = defaultdict(lambda: defaultdict(lambda: ([], [])))
    for row in csv.DictReader(open(f"{eval_dir}/episodes.csv")):
        mpjpe, success = per[safety.method_of(row["method"])][row["humans"]]
        mpjpe.append(float(row["mpjpe_mm"]))
        success.append(float(row["success_rate_200mm"]))

    def mean(values):
        values = [v for v in values if math.isfinite(v)]
        return sum(values) / len(values) if values else math.nan

    return {
        m: tuple(mean([mean(pair[k]) for pair in counts.values()]) for k in (0, 1))
        for m, counts in per.items()
    }


def near_steps(eval_dir):
    """method -> steps with a camera within 0.5 m of someone (the histograms' counts)."""
    near = defaultdict(int)
    for row in csv.DictReader(open(f"{eval_dir}/histograms.csv")):
        if row["metric"] == "min_camera_human_distance_m" and float(row["bin_high"]) <= 0.5:
            near[safety.method_of(row["method"])] += int(row["count"])
    return near


def main(args):
    settings = [a.split("=", 1) for a in args]
    if not settings or any(len(s) != 2 for s in settings):
        sys.exit(__doc__)
    sweeps = [(name, accuracy(d), safety.sweep_safety(d), near_steps(d)) for name, d in settings]
    reference = sweeps[0][1]
    methods = list(dict.fromkeys(m for _, acc, _, _ in sweeps for m in acc))
    print("| setting | method | MPJPE (mm) | change (mm) | success rate | mean closest (m) | smallest (m) | steps within 0.5 m |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name, acc, safe, near in sweeps:
        for m in methods:
            if m not in acc:
                continue
            mpjpe, success = acc[m]
            change = mpjpe - reference[m][0] if m in reference else math.nan
            mean_closest, smallest, share = safe[m]
            print(
                f"| {name} | {m} | {mpjpe:.1f} | {change:+.1f} | {success:.3f} | {mean_closest:.2f} | "
                f"{smallest:.2f} | {near[m]} ({100 * share:.1f} %) |"
            )


if __name__ == "__main__":
    main(sys.argv[1:])
