"""Frequency-domain analysis from Python against `flutterlab flutter --json`."""

import numpy as np
import pytest

import flutterlab


@pytest.mark.parametrize("method", ["theodorsen", "eigen", "selberg"])
def test_flutter_equals_the_cli(root, cli_json, method):
    path = "scenarios/ch10_case1_none.ron"
    expected = cli_json("flutter", path, "--method", method, "--json")
    got = flutterlab.Scenario.load(root / path).flutter(method)
    assert got == expected


def test_flutter_with_drop_and_set(root, cli_json):
    path = "scenarios/table14_2_leading.ron"
    expected = cli_json("flutter", path, "--drop", "H4,A4", "--set",
                        "controller.inner.leading.gain=RadPerRad(1.0)", "--json")
    sc = flutterlab.Scenario.load(root / path,
                                  set={"controller.inner.leading.gain": "RadPerRad(1.0)"})
    assert sc.flutter(drop=["H4", "A4"]) == expected


def test_vg_table_is_the_eigen_methods(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "ch10_case1_none.ron")
    eig = sc.flutter("eigen")
    # the eigen method sweeps 0..40 m/s in 41 rows: the same speeds give the same table
    vg = sc.vg(np.linspace(0.0, 40.0, 41))
    assert np.array_equal(vg["speed_mps"], [r["speed_mps"] for r in eig["vg"]["rows"]])
    assert vg["modes"] == eig["vg"]["modes"]
    for i, row in enumerate(eig["vg"]["rows"]):
        assert list(vg["damping_ratio"][i]) == [m["damping_ratio"] for m in row["modes"]]
    assert vg["critical"] == eig["vg"]["critical"]
    assert vg["critical"]["speed_mps"] == eig["flutter_speed_mps"]
    # still air: every mode damped
    assert (vg["damping_ratio"][0] > 0).all()
    assert np.allclose(vg["frequency_hz"], vg["omega_rad_s"] / (2 * np.pi))


def test_vg_needs_even_speeds(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "ch10_case1_none.ron")
    with pytest.raises(ValueError, match="evenly"):
        sc.vg([0.0, 1.0, 3.0])


def test_bad_method(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "ch10_case1_none.ron")
    with pytest.raises(ValueError, match="theodorsen"):
        sc.flutter("nope")
