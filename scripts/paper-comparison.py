#!/usr/bin/env python3
"""Writes the measured part of docs/paper-comparison.md: each of the paper's claims beside our
number, as ratios where absolute values differ, marked reproduced or not, from the committed
result files (results/table1/eval/table1.csv, results/baselines/fixed_cameras/summary.csv).
The text between the `<!-- claims:start -->` and `<!-- claims:end -->` markers is replaced; the
rest of the page (what was investigated) is prose.

A claim "A beats B" counts as reproduced when our A is lower in MPJPE and the 95 % bootstrap
interval of the difference excludes 0 in A's favour (Table 1), or when the ordering holds
(the fixed-camera rows, which have no interval); it is provisional while a learned method has
fewer than 3 training seeds.

Usage: scripts/paper-comparison.py
"""
import csv
import pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs/paper-comparison.md"
OURS = "Ours (CTCR+WDL)"

# The paper's Table 1 (3 cameras, Blank, mean over 1..6 people), MPJPE in mm.
PAPER_TABLE1 = {
    "Fixed": 122.4,
    "MAPPO": 71.6,
    "AirCapRL-style": 70.2,
    "Rule-based": 70.0,
    OURS: 56.7,
}
# The paper's per-scene table, Blank, 6 people: Fixed, Fixed+RANSAC, Fixed+RANSAC+TS.
PAPER_FIXED = {
    3: (142.0, 129.0, 123.5),
    4: (122.3, 116.6, 106.0),
    5: (87.0, 72.3, 77.7),
}


def table1_rows():
    path = ROOT / "results/table1/eval/table1.csv"
    return {r["method"]: r for r in csv.DictReader(open(path))} if path.exists() else {}


def table1_claims(rows):
    lines = [
        "### Table 1: 3 cameras, Blank, mean over 1..6 people (`results/table1`)",
        "",
        "| claim | the paper | ours | difference to ours, 95 % interval (mm) | seeds | status |",
        "|---|---:|---:|---:|---:|---|",
    ]
    ours = rows.get(OURS)
    for method in [
        "Fixed", "Rule-based", "MAPPO", "AirCapRL-style", "Shaped terms alone", "MAPPO+CTCR", "Rule-based (tuned)"
    ]:
        paper = PAPER_TABLE1.get(method)
        paper_text = f"{PAPER_TABLE1[OURS] / paper:.2f}" if paper else "(no number in the paper)"
        row = rows.get(method)
        if ours is None or row is None:
            lines.append(f"| ours / {method} | {paper_text} | - | - | - | not yet trained |")
            continue
        ratio = float(ours["mpjpe_mm_mean"]) / float(row["mpjpe_mm_mean"])
        lo, hi = float(row["mpjpe_mm_diff_lo"]), float(row["mpjpe_mm_diff_hi"])
        seeds = min(int(ours["seeds"]), int(row["seeds"]) if row["seeds"] != "0" else 3)
        if lo > 0:
            finding = "ours is better"
        elif hi < 0:
            finding = f"{method} is better"
        else:
            finding = "no difference (the interval holds 0)"
        if paper is None:
            status = finding  # not the paper's claim: a finding of ours
        else:
            status = ("reproduced: " if lo > 0 else "not reproduced: ") + finding
        if seeds < 3:
            status += f" (provisional: {seeds} of 3 seeds)"
        lines.append(
            f"| ours / {method} | {paper_text} | {ratio:.2f} "
            f"({float(ours['mpjpe_mm_mean']):.1f} / {float(row['mpjpe_mm_mean']):.1f} mm) | "
            f"[{lo + 0.0:.1f}, {hi + 0.0:.1f}] | {seeds} | {status} |"
        )
    return lines


def fixed_claims():
    path = ROOT / "results/baselines/fixed_cameras/summary.csv"
    mean = {}
    for r in csv.DictReader(open(path)):
        if r["scene"] == "blank" and r["humans"] == "6":
            mean[(r["method"], int(r["cameras"]))] = float(r["mpjpe_mm_mean"])
    lines = [
        "",
        "### Fixed cameras, Blank, 6 people (`results/baselines/fixed_cameras`)",
        "",
        "| cameras | claim | the paper (mm) | ours (mm) | status |",
        "|---:|---|---|---|---|",
    ]
    for cameras, (fixed, ransac, ts) in PAPER_FIXED.items():
        ours = (mean[("Fixed", cameras)], mean[("Fixed+RANSAC", cameras)], mean[("Fixed+RANSAC+TS", cameras)])
        for claim, a, b in [("RANSAC beats plain DLT", 1, 0), ("smoothing beats RANSAC", 2, 1)]:
            paper_holds = (fixed, ransac, ts)[a] < (fixed, ransac, ts)[b]
            ours_holds = ours[a] < ours[b]
            text = claim if paper_holds else claim.replace("beats", "does not beat")
            status = "reproduced" if paper_holds == ours_holds else "not reproduced"
            lines.append(
                f"| {cameras} | {text} | {(fixed, ransac, ts)[a]:.1f} vs {(fixed, ransac, ts)[b]:.1f} | "
                f"{ours[a]:.1f} vs {ours[b]:.1f} | {status} |"
            )
    return lines


def main():
    lines = table1_claims(table1_rows()) + fixed_claims()
    block = "<!-- claims:start -->\n" + "\n".join(lines) + "\n<!-- claims:end -->"
    text = PAGE.read_text()
    head, rest = text.split("<!-- claims:start -->", 1)
    _, tail = rest.split("<!-- claims:end -->", 1)
    PAGE.write_text(head + block + tail)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
