#!/usr/bin/env bash
# Copies the Blank MPJPE table of results/baselines/fixed_cameras/summary.md (made by
# `activepose eval --config configs/eval/fixed_cameras.toml --out results/baselines/fixed_cameras`)
# into README.md between the baselines markers, so the README never carries numbers by hand.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 - <<'PY'
import re
summary = open("results/baselines/fixed_cameras/summary.md").read()
start = summary.index("| cameras | Fixed |")
table = summary[start:summary.index("### blank, 6 people: Success")].strip()
readme = open("README.md").read()
block = "<!-- baselines:start -->\n" + table + "\n<!-- baselines:end -->"
readme = re.sub(r"<!-- baselines:start -->.*?<!-- baselines:end -->", lambda _: block, readme, flags=re.S)
open("README.md", "w").write(readme)
PY
echo "README.md baselines table updated"
