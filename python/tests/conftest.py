"""Shared fixtures: the repository root and the `flutterlab` CLI the Python results are
checked against (FLUTTERLAB_BIN, else target/{debug,release}/flutterlab under
CARGO_TARGET_DIR or the repository)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python" / "examples"))


def _find_cli():
    exe = os.environ.get("FLUTTERLAB_BIN")
    if exe:
        return Path(exe)
    dirs = [Path(os.environ["CARGO_TARGET_DIR"])] if os.environ.get("CARGO_TARGET_DIR") else []
    dirs.append(ROOT / "target")
    for d in dirs:
        for profile in ("debug", "release"):
            p = d / profile / "flutterlab"
            if p.exists():
                return p
    return None


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture
def ctrl_c():
    """Ctrl-C as a terminal delivers it, `ctrl_c(after_s)`: `_thread.interrupt_main` from a
    timer. Python's own SIGINT handler is installed for the test: a process started in the
    background (`cmd &` in a script) inherits SIGINT ignored, and then `interrupt_main` does
    nothing."""
    import _thread
    import signal
    import threading

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timers = []

    def arm(after_s):
        t = threading.Timer(after_s, _thread.interrupt_main)
        timers.append(t)
        t.start()

    yield arm
    for t in timers:
        t.cancel()
    signal.signal(signal.SIGINT, previous)


@pytest.fixture(scope="session")
def cli():
    """Run the CLI: cli(args..., check=True) -> CompletedProcess (text)."""
    exe = _find_cli()
    if exe is None:
        pytest.fail("no flutterlab binary: build it (cargo build --bin flutterlab) or set "
                    "FLUTTERLAB_BIN")

    def run(*args, check=True):
        p = subprocess.run([str(exe), *map(str, args)], cwd=ROOT, capture_output=True,
                           text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"flutterlab {' '.join(map(str, args))} exited "
                                 f"{p.returncode}: {p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    def run(*args):
        return json.loads(cli(*args).stdout)

    return run
