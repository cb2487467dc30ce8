#!/usr/bin/env bash
# Makes the README's viewer screenshot, docs/images/viewer-5cams.png: a 5-camera episode in
# the wilderness (hills, trees, rocks), recorded, converted to Rerun data and rendered by the
# headless viewer at the last step. The window is 1280x800; the viewer renders at 2x, and
# Pillow (installed into the viewer's virtual environment) scales the PNG back to 1280x800
# and quantises it to 256 colours (octree: the key colours stay exact) to keep it small.
#
#   bash scripts/viewer-screenshot.sh [OUT.png]
#
# Installs the viewer first (scripts/install-viewer.sh, which also switches its usage
# analytics off) and builds activepose with the `viewer` feature (release; the first build
# compiles about 400 more crates).
set -euo pipefail
cd "$(dirname "$0")/.."

out="${1:-docs/images/viewer-5cams.png}"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/activepose/target}"
rerun="$(bash scripts/install-viewer.sh)"
venv="${ACTIVEPOSE_RERUN_VENV:-$HOME/.cache/activepose/rerun-0.36.3}"
"$venv/bin/python" -c "import PIL" 2>/dev/null || "$venv/bin/pip" install --quiet "pillow==13.0.0"
cargo build --release --locked -p activepose-cli --features viewer
bin="$CARGO_TARGET_DIR/release/activepose"

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
"$bin" simulate --scene wilderness --cams 5 --humans 6 --episodes 1 --steps 120 --seed 3 \
  --record "$tmp/rec.json"
"$bin" view "$tmp/rec.json" --save "$tmp/rec.rrd" --at-end
"$rerun" rrd verify "$tmp/rec.rrd"
# RUST_LOG=error: no log notifications over the views; XDG_DATA_HOME: no saved viewer state;
# XDG_RUNTIME_DIR: a private one where none is set (the viewer complains otherwise).
RUST_LOG=error XDG_DATA_HOME="$tmp/xdg-data" XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$tmp}" \
  timeout 300 "$rerun" --port auto --bind 127.0.0.1 --headless --window-size 1280x800 \
  --screenshot-to "$tmp/shot.png" "$tmp/rec.rrd"
mkdir -p "$(dirname "$out")"
"$venv/bin/python" - "$tmp/shot.png" "$out" <<'PY'
import sys
from PIL import Image

image = Image.open(sys.argv[1]).convert("RGB")
image = image.resize((1280, image.height * 1280 // image.width), Image.LANCZOS)
image.quantize(colors=256, method=Image.Quantize.FASTOCTREE, kmeans=1).save(
    sys.argv[2], optimize=True
)
PY
echo "wrote $out ($(wc -c <"$out") bytes)"
