"""Controllers written in Python: the Table 14.2 law reproduces the built-in one to the byte,
and a faulty controller stops its run with a readable recording and a Python error naming
the tick."""

import math

import numpy as np
import pytest

import flutterlab
from table14_2_controller import Table142Law

from helpers import assert_same_run, summary_without_path


def table14_2(root, duration=3.0):
    return flutterlab.Scenario.load(root / "scenarios" / "table14_2_both.ron",
                                    set={"run.duration_s": duration})


def test_python_table14_2_law_gives_the_builtin_recording(tmp_path, root, cli):
    sc = table14_2(root)
    cli("run", "scenarios/table14_2_both.ron", "--out", tmp_path / "cli", "--set",
        "run.duration_s=3.0")
    law = Table142Law(tick_s=sc.control_period_s)
    run = sc.run(controller=law, record=tmp_path / "py" / "table14_2_both.mcap")
    a = (tmp_path / "py" / "table14_2_both.mcap").read_bytes()
    b = (tmp_path / "cli" / "table14_2_both.mcap").read_bytes()
    assert a == b
    builtin = flutterlab.read_recording(tmp_path / "cli" / "table14_2_both.mcap")
    assert_same_run(run, builtin)
    # the law acted: the flaps moved, and the trigger fired at the release (45 mm > 40 mm)
    assert np.abs(run.flaps).max() > math.radians(1.0)
    assert run.summary["control_trigger_s"] == 0.0
    assert summary_without_path(run.summary) == summary_without_path(builtin.summary)


def test_a_second_run_starts_from_reset(root):
    sc = table14_2(root, 1.0)
    law = Table142Law(tick_s=sc.control_period_s)
    assert_same_run(sc.run(controller=law), sc.run(controller=law))


class Faulty:
    def __init__(self, tick, what):
        self.at, self.what = tick, what
        self.n = 0
        self.resets = 0

    def reset(self):
        self.resets += 1
        self.n = 0

    def step(self, inp):
        assert inp.tick == self.n
        self.n += 1
        if inp.tick == self.at:
            if self.what == "raise":
                raise ZeroDivisionError("bad law")
            if self.what == "nan":
                return [float("nan")] + [0.0] * 7
            if self.what == "range":
                return [0.0] * 7 + [math.radians(31.0)]
            if self.what == "short":
                return [0.0] * 7
            if self.what == "str":
                return "0" * 8
        return np.zeros(8)


@pytest.mark.parametrize("what,text", [
    ("raise", "step raised at tick 40 (t = 0.2000 s): ZeroDivisionError: bad law"),
    ("nan", "non-finite set-point NaN for flap_l1 at tick 40 (t = 0.2000 s)"),
    ("range", "set-point 31.000° for flap_t4 at tick 40 (t = 0.2000 s) beyond the limit ±30.000°"),
    ("short", "step returned 7 set-points at tick 40 (t = 0.2000 s)"),
    ("str", "step returned a string at tick 40 (t = 0.2000 s)"),
])
def test_faults_stop_the_run_and_name_the_tick(tmp_path, root, what, text):
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron",
                                  set={"run.duration_s": 2.0})
    ctl = Faulty(40, what)
    path = tmp_path / "fault.mcap"
    with pytest.raises(flutterlab.ControllerError) as e:
        sc.run(controller=ctl, record=path)
    err = e.value
    assert text in str(err)
    assert err.tick == 40 and abs(err.t_s - 0.2) < 1e-12
    assert ctl.resets == 1 and ctl.n == 41
    if what == "raise":
        assert isinstance(err.__cause__, ZeroDivisionError)
    # the run stopped at that tick; the recording is finalized and says why
    assert err.run.t[-1] <= 0.2 + 1e-9
    assert err.run.summary["stop_kind"] == "component_fault"
    rec = flutterlab.read_recording(path)
    assert rec.complete
    assert rec.summary["stop_kind"] == "component_fault"
    assert text in rec.summary["stop_reason"]
    assert rec.events[-1]["kind"] == "abort"
    assert isinstance(err, flutterlab.RunError)


def test_not_a_controller(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron")
    with pytest.raises(TypeError, match="step"):
        sc.run(controller=object(), duration_s=0.1)


def test_inputs_carry_the_board_fields(root):
    seen = []

    class Probe:
        def step(self, inp):
            seen.append((inp.tick, inp.t_s, inp.lasers_mm, inp.alpha_rad, inp.h_m,
                         inp.beta_rad, inp.local_heave_m, inp.flap_angle_rad,
                         inp.motor_current_a, inp.wind_mps))
            return [0.0] * 8

    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron")
    run = sc.run(controller=Probe(), duration_s=0.5)
    assert [s[0] for s in seen] == list(range(len(seen)))
    assert len(seen) == int(round(0.5 / sc.control_period_s)) + 1 or len(seen) == int(
        round(0.5 / sc.control_period_s))
    dt = np.diff([s[1] for s in seen])
    assert np.allclose(dt, sc.control_period_s, rtol=0, atol=1e-12)
    t0 = seen[0]
    assert len(t0[2]) == 4 and len(t0[6]) == 4 and len(t0[7]) == 8 and len(t0[8]) == 8
    # released from 25 mm: the first tick sees the pull-up, as the recording's lasers do
    assert t0[2] == tuple(run.lasers_mm[0])
