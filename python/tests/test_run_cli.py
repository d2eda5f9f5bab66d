"""`Scenario.run` against `flutterlab run`: the same scenario gives the same recording, byte
for byte, and the same arrays, bit for bit."""

import json

import numpy as np
import pytest

import flutterlab

from helpers import assert_same_run, summary_without_path

# (scenario, duration s): the bundled decks with the built-in laws (plugin scenarios need a
# plugin build and are covered by the CLI's own tests).
CASES = [
    ("smartbridge_ch10.ron", 2.0),
    ("table14_2_both.ron", 2.0),
    ("ch10_case2_leading.ron", 1.0),
    ("truck.ron", 1.0),
]


@pytest.mark.parametrize("name,duration", CASES)
def test_same_recording_and_arrays_as_the_cli(tmp_path, root, cli, name, duration):
    spec = f"run.duration_s={duration}"
    p = cli("run", f"scenarios/{name}", "--out", tmp_path / "cli", "--set", spec, "--json")
    cli_summary = json.loads(p.stdout)
    sc = flutterlab.Scenario.load(root / "scenarios" / name, set={"run.duration_s": duration})
    stem = sc.name
    mine = tmp_path / "py" / f"{stem}.mcap"
    run = sc.run(record=mine)
    theirs = tmp_path / "cli" / f"{stem}.mcap"
    assert mine.read_bytes() == theirs.read_bytes()
    rec = flutterlab.read_recording(theirs)
    assert rec.complete
    assert_same_run(run, rec)
    assert summary_without_path(run.summary) == summary_without_path(cli_summary)
    assert run.recording == str(mine)
    assert len(run) == int(round(duration / sc.record_period_s)) + 1


def test_run_without_recording_equals_the_recorded_one(tmp_path, root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron",
                                  set={"run.duration_s": 1.0})
    a = sc.run()
    b = sc.run(record=tmp_path / "x.mcap")
    assert a.recording is None
    assert_same_run(a, b)
    assert_same_run(a, flutterlab.read_recording(tmp_path / "x.mcap"))


def test_run_columns_and_units(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron")
    run = sc.run(duration_s=1.0)
    n = len(run)
    assert run.flaps.shape == (n, 8) and run.lasers.shape == (n, 4)
    assert run.currents.shape == (n, 8) and run.wind_sections.shape == (n, 4)
    assert np.array_equal(run.lasers, run.lasers_mm * 1e-3)
    assert run.t[0] == 0.0 and abs(run.t[1] - sc.record_period_s) < 1e-15
    # released from a 25 mm pull-up of the upwind edge: the lasers see it at t = 0
    assert np.abs(run.lasers_mm[0]).max() > 10.0
    assert run.events[0]["kind"] == "release"
    assert run.summary["completed"] and run.completed
    assert not run.flaps.flags.writeable


def test_to_pandas(root):
    pd = pytest.importorskip("pandas")
    run = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron").run(duration_s=0.5)
    df = run.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert len(df) == len(run)
    assert np.array_equal(df["alpha"].to_numpy(), run.alpha)
    assert np.array_equal(df["flap_t4"].to_numpy(), run.flaps[:, 7])
    assert df.index.name == "t"


def test_bad_duration(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron")
    with pytest.raises(ValueError, match="duration_s"):
        sc.run(duration_s=-1.0)


def test_unwritable_recording_is_a_run_error(root, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron")
    with pytest.raises(flutterlab.RunError) as e:
        sc.run(duration_s=0.1, record=blocker / "x.mcap")
    assert e.value.exit_code == 4


def test_rrd_needs_the_rerun_build(root, tmp_path):
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron")
    if flutterlab.has_rerun():
        sc.run(duration_s=0.2, rrd=tmp_path / "x.rrd")
        assert (tmp_path / "x.rrd").stat().st_size > 0
    else:
        with pytest.raises(flutterlab.FlutterlabError, match="rerun"):
            sc.run(duration_s=0.2, rrd=tmp_path / "x.rrd")


def test_ctrl_c_stops_a_long_run_cleanly(root, tmp_path, ctrl_c):
    import time

    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron")
    path = tmp_path / "long.mcap"
    t0 = time.perf_counter()
    ctrl_c(0.5)
    with pytest.raises(KeyboardInterrupt):
        sc.run(duration_s=3600.0, record=path)
    assert time.perf_counter() - t0 < 30.0
    rec = flutterlab.read_recording(path)
    assert rec.summary["stop_kind"] == "interrupted"
    assert 0 < rec.t[-1] < 3600.0
