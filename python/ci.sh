#!/usr/bin/env bash
# CI of the Python package (python/): a fresh virtual environment filled from PyPI, the
# module built and installed into it (maturin develop, the dev profile that `cargo test`
# uses), pytest, then every example (PNGs in out/python/).
# Part of the test command (README, .ci/run): `cargo test --workspace && bash python/ci.sh`; the
# tests compare with the `flutterlab` binary of the same target folder.
# Cost on a 2-core machine shared with another engineer's builds (load 4-6, under nice -n 19,
# one measurement each, docs/python.md#tests): from an empty target folder 91 min, of which
# 72 min the workspace test build below (nothing when `cargo test --workspace` ran first) and
# 18 min the module; warm 78 s (60 s of it the venv and pip, from pip's cache).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
PYTHON="${PYTHON:-python3}"
VENV="$CARGO_TARGET_DIR/flutterlab-python-ci-venv"
t0=$(date +%s)
lap() { echo "python/ci.sh: $1 after $(( $(date +%s) - t0 )) s"; }
rm -rf "$VENV"
"$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "maturin>=1.9,<2" \
    pytest numpy pandas matplotlib
lap "virtual environment filled"
# The `flutterlab` binary the tests compare with, built as `cargo test --workspace` builds it:
# the same packages, targets and so features, so after that command nothing is rebuilt here.
# (`cargo build --bin flutterlab` or `--workspace --bins` leave the dev-dependencies out of
# feature unification and rebuild about 80 units, nalgebra and the Rerun SDK among them.)
cargo test --workspace --no-run
export FLUTTERLAB_BIN="$CARGO_TARGET_DIR/debug/flutterlab"
[ -x "$FLUTTERLAB_BIN" ] || { echo "python/ci.sh: no $FLUTTERLAB_BIN" >&2; exit 1; }
lap "flutterlab binary built"
(
    # maturin develop installs into the active environment
    export VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH"
    maturin develop --manifest-path python/Cargo.toml --quiet
)
lap "environment and module ready"
"$VENV/bin/python" -m pytest python/tests -q -p no:cacheprovider
lap "pytest done"
mkdir -p out/python
for ex in quickstart vg_plot flutter_map campaign_compare table14_2_controller; do
    "$VENV/bin/python" "python/examples/$ex.py" out/python
done
echo "python/ci.sh: done in $(( $(date +%s) - t0 )) s"
