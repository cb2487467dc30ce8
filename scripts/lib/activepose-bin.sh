# Sourced by the scripts under scripts/: sets `bin` to the activepose CLI to run.
# ACTIVEPOSE_BIN names an already built binary, used as it is (a copy that no concurrent build
# in the same target directory can replace while a queue of runs goes on); otherwise the
# release build of this checkout, built first (honours CARGO_TARGET_DIR, as cargo does).
# Build output goes to stderr, so a script's stdout stays its own. A script that needs a CLI
# feature sets `features` (e.g. `features=planesweep`) before sourcing this.
if [ -n "${ACTIVEPOSE_BIN:-}" ]; then
  bin="$ACTIVEPOSE_BIN"
else
  cargo build --release --locked -p activepose-cli ${features:+--features "$features"} >&2
  bin="${CARGO_TARGET_DIR:-target}/release/activepose"
fi
