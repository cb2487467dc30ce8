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
import importlib.util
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


# The paper's per-scene tables, 6 people, 3/4/5 cameras: ours, and the best fixed baseline
# (the lowest of Fixed, Fixed+RANSAC, Fixed+RANSAC+TS and Fixed PlaneSweep).
PAPER_SCENES = {
    "blank": ((73.3, 54.7, 51.6), (123.3, 106.0, 72.3)),
    "school_gym": ((99.4, 67.7, 64.6), (132.6, 120.3, 76.8)),
    "urban_street": ((103.6, 66.4, 61.9), (160.3, 154.5, 94.1)),
    "wilderness": ((72.6, 71.3, 54.3), (139.2, 129.5, 74.9)),
}
FIXED_METHODS = ["Fixed", "Fixed+RANSAC", "Fixed+RANSAC+TS", "Fixed+PlaneSweep"]
# The paper's per-scene tables, 6 people, 3/4/5 cameras: Fixed (DLT) and Fixed PlaneSweep.
PAPER_PLANESWEEP = {
    "blank": ((142.0, 122.3, 87.0), (123.3, 116.4, 86.5)),
    "school_gym": ((149.1, 133.3, 100.2), (132.6, 120.3, 92.8)),
    "urban_street": ((513.4, 279.4, 136.7), (160.3, 154.5, 106.5)),
    "wilderness": ((234.0, 165.6, 108.1), (139.2, 129.5, 95.1)),
}
# The larger fixed topologies (plain DLT, Blank, 6 people) against 5 active cameras (ours).
PAPER_TOPOLOGIES_BEST_MM = 78.5  # octagon8, the best of the six
PAPER_OURS_5_MM = 51.6
# Ours' MPJPE change under each disturbance (3 cameras, mm).
PAPER_ROBUSTNESS = {"ema": 0.8, "noise": 2.1, "ema_noise": 3.9}
# A disturbance "keeps ours robust" when its MPJPE rises by less than this share of the plain
# setting's (the paper's largest change, both at once, is 7.6 % of its 51.6 mm).
ROBUST_SHARE = 0.10


def summary_rows(path):
    """(method, scene, team, humans) -> row of an eval sweep's summary.csv ({} when absent)."""
    path = ROOT / path
    if not path.exists():
        return {}
    return {(r["method"], r["scene"], r["team"], r["humans"]): r for r in csv.DictReader(open(path))}


def scene_claims():
    rows = summary_rows("results/scenes/eval/summary.csv")
    lines = [
        "",
        "### Scenes, 6 people: ours against the best fixed baseline (`results/scenes`)",
        "",
        "| scene | cameras | the paper: ours / best fixed | ours / best fixed | ours (mm) | best fixed (mm) | status |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    if not rows:
        return lines + ["| - | - | - | - | - | - | not yet evaluated (scripts/reproduce-paper.sh) |"]
    for scene, (paper_ours, paper_fixed) in PAPER_SCENES.items():
        for k, cameras in enumerate((3, 4, 5)):
            key = lambda m: (m, scene, str(cameras), "6")
            ours, which = rows.get(key(OURS)), OURS
            if ours is None:
                ours, which = rows.get(key("Ours (3-camera model)")), "the 3-camera model"
            fixed = [rows[key(m)] for m in FIXED_METHODS if key(m) in rows]
            paper_ratio = paper_ours[k] / paper_fixed[k]
            if ours is None or not fixed:
                lines.append(f"| {scene} | {cameras} | {paper_ratio:.2f} | - | - | - | not yet evaluated |")
                continue
            best = min(fixed, key=lambda r: float(r["mpjpe_mm_mean"]))
            o, b = float(ours["mpjpe_mm_mean"]), float(best["mpjpe_mm_mean"])
            status = ("reproduced" if o < b else "not reproduced") + (
                "" if which == OURS else " (with the 3-camera model: this size is not trained yet)"
            )
            lines.append(
                f"| {scene} | {cameras} | {paper_ratio:.2f} | {o / b:.2f} | {o:.1f} | "
                f"{b:.1f} ({best['method']}) | {status} |"
            )
    return lines


def planesweep_claims():
    rows = summary_rows("results/scenes/eval/summary.csv")
    lines = [
        "",
        "### Scenes, 6 people: PlaneSweepPose against the DLT, fixed cameras (`results/scenes`)",
        "",
        "The model is trained in Blank only (`results/planesweep`), the paper's per camera setup.",
        "",
        "| scene | cameras | the paper: PlaneSweep / DLT | ours: PlaneSweep / DLT | PlaneSweep (mm) | DLT (mm) | status |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for scene, (paper_dlt, paper_sweep) in PAPER_PLANESWEEP.items():
        for k, cameras in enumerate((3, 4, 5)):
            key = lambda m: (m, scene, str(cameras), "6")
            dlt, sweep = rows.get(key("Fixed")), rows.get(key("Fixed+PlaneSweep"))
            paper_ratio = paper_sweep[k] / paper_dlt[k]
            if dlt is None or sweep is None:
                lines.append(f"| {scene} | {cameras} | {paper_ratio:.2f} | - | - | - | not yet evaluated |")
                continue
            d, w = float(dlt["mpjpe_mm_mean"]), float(sweep["mpjpe_mm_mean"])
            status = "reproduced" if (w < d) == (paper_sweep[k] < paper_dlt[k]) else "not reproduced"
            lines.append(
                f"| {scene} | {cameras} | {paper_ratio:.2f} | {w / d:.2f} | {w:.1f} | {d:.1f} | {status} |"
            )
    return lines


def topology_claims():
    topo = summary_rows("results/baselines/topologies/summary.csv")
    scenes = summary_rows("results/scenes/eval/summary.csv")
    lines = [
        "",
        "### More fixed cameras against 5 active ones, Blank, 6 people (`results/scenes/topologies.md`)",
        "",
        "| claim | the paper (mm) | ours (mm) | status |",
        "|---|---:|---:|---|",
    ]
    fixed = [(r["team"], float(r["mpjpe_mm_mean"])) for (m, _, team, _), r in topo.items()
             if m == "Fixed" and not team.isdigit()]
    ours = scenes.get((OURS, "blank", "5", "6")) or scenes.get(("Ours (3-camera model)", "blank", "5", "6"))
    if not fixed or ours is None:
        return lines + ["| 5 active cameras beat every larger fixed topology | - | - | not yet evaluated |"]
    team, best = min(fixed, key=lambda t: t[1])
    o = float(ours["mpjpe_mm_mean"])
    which = "" if ours["method"] == OURS else " (the 3-camera model flying 5)"
    lines.append(
        f"| 5 active cameras (ours{which}) beat every larger fixed topology (plain DLT) | "
        f"{PAPER_OURS_5_MM} vs {PAPER_TOPOLOGIES_BEST_MM} | {o:.1f} vs {best:.1f} ({team}) | "
        f"{'reproduced' if o < best else 'not reproduced'} |"
    )
    return lines


def robustness_claims():
    lines = [
        "",
        "### Robustness, 3 cameras, Blank, 1..6 people (`results/robustness`)",
        "",
        f"A disturbance leaves ours robust when its MPJPE rises by less than {ROBUST_SHARE:.0%} of the plain setting's.",
        "",
        "| setting | the paper: change (mm) | ours: change (mm) | status |",
        "|---|---:|---:|---|",
    ]
    base = ROOT / "results/robustness"
    if not (base / "plain/eval/episodes.csv").exists():
        return lines + ["| - | - | - | not yet evaluated (scripts/reproduce-paper.sh) |"]
    spec = importlib.util.spec_from_file_location("robustness_table", ROOT / "scripts/robustness-table.py")
    table = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(table)
    plain = table.accuracy(base / "plain/eval").get(OURS)
    for setting, paper in PAPER_ROBUSTNESS.items():
        path = base / setting / "eval"
        now = table.accuracy(path).get(OURS) if (path / "episodes.csv").exists() else None
        if plain is None or now is None:
            lines.append(f"| {setting} | +{paper} | - | not yet evaluated |")
            continue
        change = now[0] - plain[0]
        status = "reproduced" if change < ROBUST_SHARE * plain[0] else "not reproduced"
        lines.append(f"| {setting} | +{paper} | {change:+.1f} (of {plain[0]:.1f}) | {status} |")
    return lines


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


# The 2-camera WDL ablation: each variant's name in results/wdl_ablation, without to with.
WDL_VARIANTS = [
    "CTCR without WDL",
    "CTCR + WDL without agent dynamics",
    "CTCR + WDL without human prediction",
]
WDL_OURS = "CTCR + WDL (ours)"


def wdl_ablation_claims():
    lines = [
        "",
        "### The WDL ablation, 2 cameras, mean over 1..6 people (`results/wdl_ablation`)",
        "",
        "The paper: MPJPE falls as WDL losses are added (its appendix figure), and WDL helps most at 2",
        "cameras and in unseen scenes. A row is provisional while a variant has fewer than 3 training seeds.",
        "",
        "| scene | claim | ours (mm) | variant (mm) | variant - ours, 95 % interval (mm) | status |",
        "|---|---|---:|---:|---:|---|",
    ]
    base = ROOT / "results/wdl_ablation/eval"
    for scene in ["blank", "school_gym", "urban_street", "wilderness"]:
        path = base / f"table1_{scene}.csv"
        if not path.exists():
            lines.append(f"| {scene} | - | - | - | - | not yet evaluated (scripts/reproduce-paper.sh) |")
            continue
        rows = {r["method"]: r for r in csv.DictReader(open(path))}
        ours = float(rows[WDL_OURS]["mpjpe_mm_mean"])
        seeds_of = lambda name: int(rows[name]["seeds"]) or 1
        provisional = lambda *names: (
            f" (provisional: {min(map(seeds_of, names))} of 3 seeds)" if min(map(seeds_of, names)) < 3 else ""
        )
        for variant in WDL_VARIANTS:
            row = rows[variant]
            lo, hi = float(row["mpjpe_mm_diff_lo"]), float(row["mpjpe_mm_diff_hi"])
            if lo > 0:
                status = "reproduced: ours is better"
            elif hi < 0:
                status = "not reproduced: the variant is better"
            else:
                status = "not reproduced: no difference (the interval holds 0)"
            lines.append(
                f"| {scene} | full WDL beats {variant.replace('CTCR + WDL ', '')} | {ours:.1f} | "
                f"{float(row['mpjpe_mm_mean']):.1f} | [{lo + 0.0:.1f}, {hi + 0.0:.1f}] | {status}{provisional(WDL_OURS, variant)} |"
            )
        none = float(rows[WDL_VARIANTS[0]]["mpjpe_mm_mean"])
        partial = [float(rows[v]["mpjpe_mm_mean"]) for v in WDL_VARIANTS[1:]]
        holds = none > max(partial) and min(partial) > ours
        lines.append(
            f"| {scene} | no WDL > each partial WDL > full WDL | {ours:.1f} | {none:.1f} (none), "
            f"{' and '.join(f'{v:.1f}' for v in partial)} (partial) | - | "
            f"{'reproduced' if holds else 'not reproduced'}{provisional(WDL_OURS, *WDL_VARIANTS)} |"
        )
    return lines


def main():
    lines = (
        table1_claims(table1_rows()) + fixed_claims() + scene_claims() + planesweep_claims()
        + topology_claims()
        + robustness_claims() + wdl_ablation_claims()
    )
    block = "<!-- claims:start -->\n" + "\n".join(lines) + "\n<!-- claims:end -->"
    text = PAGE.read_text()
    head, rest = text.split("<!-- claims:start -->", 1)
    _, tail = rest.split("<!-- claims:end -->", 1)
    PAGE.write_text(head + block + tail)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
