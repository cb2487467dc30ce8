#!/usr/bin/env python3
"""The paper's "more fixed cameras do not catch up" table: the larger fixed topologies (6..24
passive cameras, Blank, 6 people) beside 5 active cameras in the same setting, as Markdown on
standard output.

Usage: scripts/topologies-table.py TOPOLOGIES_SUMMARY_CSV SCENES_SUMMARY_CSV
  TOPOLOGIES_SUMMARY_CSV: results/baselines/topologies/summary.csv (fixed methods per topology)
  SCENES_SUMMARY_CSV: a sweep's summary.csv holding Blank, 5 cameras, 6 people for the active
  methods (results/scenes/eval/summary.csv)
"""
import csv
import sys

# The paper's numbers (its appendix): the fixed topologies' MPJPE and 5 active cameras' (ours).
PAPER_TOPOLOGIES_MM = {
    "5": 87.0,
    "two_rings6": 88.0,
    "octagon8": 78.5,
    "double_octagon16": 86.7,
    "two_octagons16": 81.7,
    "high_outer_ring16": 94.9,
    "three_rings24": 87.0,
}
PAPER_OURS_5_MM = 51.6
FIXED = ["Fixed", "Fixed+RANSAC", "Fixed+RANSAC+TS"]
# Passive methods of the scenes sweep, left out of the active rows.
PASSIVE = FIXED + ["Fixed+PlaneSweep"]


def cell(row):
    return f"{float(row['mpjpe_mm_mean']):.1f} ± {float(row['mpjpe_mm_std']):.1f}"


def main(topologies_csv, scenes_csv):
    topo = [r for r in csv.DictReader(open(topologies_csv)) if r["scene"] == "blank" and r["humans"] == "6"]
    active = [
        r
        for r in csv.DictReader(open(scenes_csv))
        if r["scene"] == "blank" and r["team"] == "5" and r["humans"] == "6" and r["method"] not in PASSIVE
    ]
    if not topo or not active:
        sys.exit(f"{topologies_csv} or {scenes_csv} holds no Blank, 6-people rows for this table")
    teams = list(dict.fromkeys(r["team"] for r in topo))
    print("MPJPE (mm, mean ± std over episodes), Blank, 6 people.")
    print()
    print(f"| team | cameras | {' | '.join(FIXED)} | the paper |")
    print("|---|---:|" + "---:|" * (len(FIXED) + 1))
    for team in teams:
        rows = {r["method"]: r for r in topo if r["team"] == team}
        cameras = next(iter(rows.values()))["cameras"]
        cells = [cell(rows[m]) if m in rows else "-" for m in FIXED]
        paper = PAPER_TOPOLOGIES_MM.get(team)
        print(f"| {team} (fixed) | {cameras} | {' | '.join(cells)} | {paper if paper else '-'} |")
    print()
    print("| 5 active cameras | MPJPE (mm) | the paper |")
    print("|---|---:|---:|")
    for r in active:
        paper = PAPER_OURS_5_MM if r["method"].startswith("Ours (CTCR+WDL)") else "-"
        print(f"| {r['method']} | {cell(r)} | {paper} |")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(*sys.argv[1:])
