#!/usr/bin/env python3
"""Compares the learning curves of training runs, block by block, as a Markdown table.

Usage: scripts/compare-curves.py [--block N] NAME=RUN_DIR [NAME=RUN_DIR ...]

Each run's metrics.csv is cut into blocks of N iterations (default 20); a column's cell is
the mean of the block's finite values. Reads: the per-step reward, MPJPE and success rate of
the training episodes, the total loss, the value loss, the target head's NLL, the gradient
norm. Two runs of one seed on two versions of the trainer that differ only in rounding
should differ by about as much as two seeds of one version, or less.
"""
import csv
import math
import sys

COLUMNS = [
    ("charts/mean_reward", "reward per step"),
    ("pose/mpjpe_mm", "MPJPE (mm)"),
    ("pose/success_rate", "success rate"),
    ("losses/loss", "total loss"),
    ("losses/value_loss", "value loss"),
    ("losses/wdl_target", "target-head NLL"),
    ("losses/grad_norm", "gradient norm"),
]


def blocks(path, size):
    rows = list(csv.DictReader(open(path)))
    out = []
    for start in range(0, len(rows), size):
        part = rows[start:start + size]
        cells = {}
        for key, _ in COLUMNS:
            values = [float(r[key]) for r in part if r.get(key) not in (None, "")]
            values = [v for v in values if math.isfinite(v)]
            cells[key] = sum(values) / len(values) if values else math.nan
        out.append((int(part[0]["iteration"]), int(part[-1]["iteration"]), cells))
    return out


def main(argv):
    size = 20
    if argv[:1] == ["--block"]:
        size, argv = int(argv[1]), argv[2:]
    if not argv:
        sys.exit(__doc__)
    runs = [arg.split("=", 1) for arg in argv]
    tables = {name: blocks(f"{path}/metrics.csv", size) for name, path in runs}
    for key, label in COLUMNS:
        print(f"**{label}** (`{key}`), mean per block of {size} iterations")
        print()
        print("| iterations | " + " | ".join(name for name, _ in runs) + " |")
        print("|---|" + "---:|" * len(runs))
        for b, (first, last, _) in enumerate(tables[runs[0][0]]):
            cells = []
            for name, _ in runs:
                table = tables[name]
                cells.append(f"{table[b][2][key]:.4g}" if b < len(table) else "")
            print(f"| {first}-{last} | " + " | ".join(cells) + " |")
        print()


if __name__ == "__main__":
    main(sys.argv[1:])
