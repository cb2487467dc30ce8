#!/usr/bin/env bash
# Installs the Rerun viewer that `activepose view` opens: the `rerun` binary of the Python
# package rerun-sdk==0.36.3 (the version of the Rust SDK the .rrd files are written with), in
# a virtual environment of its own, plus Debian's software Vulkan driver (mesa-vulkan-drivers:
# lavapipe) for headless screenshots on machines without a GPU. Then it switches the viewer's
# usage analytics off (`rerun analytics disable`; they are on by default).
#
#   bash scripts/install-viewer.sh
#
# The viewer lands in $ACTIVEPOSE_RERUN_VENV (default ~/.cache/activepose/rerun-0.36.3);
# `activepose view` finds it there by itself. The script prints the path of the real binary
# (not the Python wrapper; kill that one and the viewer keeps running): tests take it from
# $ACTIVEPOSE_RERUN. Safe to run again: it only installs what is missing.
set -euo pipefail

version=0.36.3
venv="${ACTIVEPOSE_RERUN_VENV:-$HOME/.cache/activepose/rerun-$version}"

if [ ! -x "$venv/bin/rerun" ] || ! "$venv/bin/rerun" --version 2>/dev/null | grep -q "$version"; then
  echo "== installing rerun-sdk==$version into $venv" >&2
  python3 -m venv "$venv"
  # --no-deps: the CLI needs none of the SDK's Python dependencies (numpy, pyarrow, ...).
  "$venv/bin/pip" install --quiet --no-deps "rerun-sdk==$version"
fi

if command -v apt-get >/dev/null && ! dpkg -s mesa-vulkan-drivers >/dev/null 2>&1; then
  echo "== installing mesa-vulkan-drivers (software Vulkan for headless rendering)" >&2
  sudo_cmd=""
  # -n: never wait for a password (fails instead).
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo -n"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq --no-install-recommends mesa-vulkan-drivers >/dev/null
fi

# The real binary inside the package (the bin/rerun entry point is a Python wrapper around it).
binary="$("$venv/bin/python" -c 'import os, rerun_cli; print(os.path.join(os.path.dirname(rerun_cli.__file__), "rerun"))')"
[ -x "$binary" ] || { echo "error: no rerun binary at $binary" >&2; exit 1; }

"$binary" analytics disable >/dev/null
echo "rerun's usage analytics: disabled (rerun analytics disable)" >&2
"$binary" --version >&2
echo "$binary"
