#!/usr/bin/env bash
# CI of the Python package (python/): a fresh virtual environment filled from PyPI, the
# module built and installed into it (maturin develop, the dev profile that `cargo test`
# uses, so most of the build is shared), pytest, then every example (PNGs in out/python/).
# Run by hand after `cargo test --workspace` (not yet part of .ci/run); the tests compare with the
# `flutterlab` binary of the same target folder.
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
PYTHON="${PYTHON:-python3}"
VENV="$CARGO_TARGET_DIR/flutterlab-python-ci-venv"
t0=$(date +%s)
rm -rf "$VENV"
"$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "maturin>=1.9,<2" \
    pytest numpy pandas matplotlib
cargo build --bin flutterlab
export FLUTTERLAB_BIN="$CARGO_TARGET_DIR/debug/flutterlab"
(
    # maturin develop installs into the active environment
    export VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH"
    maturin develop --manifest-path python/Cargo.toml --quiet
)
echo "python/ci.sh: environment and module ready after $(( $(date +%s) - t0 )) s"
"$VENV/bin/python" -m pytest python/tests -q -p no:cacheprovider
mkdir -p out/python
for ex in quickstart vg_plot flutter_map campaign_compare table14_2_controller; do
    "$VENV/bin/python" "python/examples/$ex.py" out/python
done
echo "python/ci.sh: done in $(( $(date +%s) - t0 )) s"
