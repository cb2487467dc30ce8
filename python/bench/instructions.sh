#!/usr/bin/env bash
# Instructions per env step of the Python package (callgrind), for each virtual environment
# given (each with its own build of the package: e.g. a base revision's and the working
# tree's), so that a change's cost is measured without the noise of a shared machine.
#
# Usage: python/bench/instructions.sh VENV... [-- STEPS]
# For each VENV and each of the raw-binding `Env.step` and an 8-instance `VecEnv.step` into
# out= buffers (python/bench/step_loop.py, 3 cameras, 6 people, Blank, CTCR, random actions):
# (instructions of STEPS env steps - instructions of none) / STEPS, startup subtracted.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
venvs=() steps=800
while [ $# -gt 0 ]; do
  case "$1" in
    --) steps="${2:?steps}"; shift 2 ;;
    *) venvs+=("$1"); shift ;;
  esac
done
command -v valgrind >/dev/null || { echo "needs valgrind (apt install valgrind)" >&2; exit 2; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
count() { # VENV MODE N -> instructions
  valgrind --tool=callgrind --callgrind-out-file="$work/cg" "$1/bin/python" "$here/step_loop.py" "$2" "$3" \
    2>"$work/err" >/dev/null
  grep -o "Collected : [0-9]*" "$work/err" | awk '{print $3}'
}
echo "| package | raw binding Env.step | VecEnv.step, 8 instances, out= |"
echo "|---|---:|---:|"
for venv in "${venvs[@]}"; do
  row="| $venv"
  for mode in env vec; do
    zero=$(count "$venv" "$mode" 0) full=$(count "$venv" "$mode" "$steps")
    row+=" | $(( (full - zero) / steps ))"
  done
  echo "$row |"
done
echo
echo "Instructions per env step (callgrind, $steps env steps less the same script with none)."
