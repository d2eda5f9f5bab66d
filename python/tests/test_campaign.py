"""Campaign workflows and the rig CSV reader."""

import numpy as np
import pytest

import flutterlab


def lists(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, dict):
        return {k: lists(x) for k, x in v.items()}
    if isinstance(v, list):
        return [lists(x) for x in v]
    return v


def test_compare_round_trip_equals_the_cli(root, cli_json):
    path = "campaigns/example/campaign.ron"
    expected = cli_json("compare", path, "--json")
    camp = flutterlab.Campaign.load(root / path)
    assert camp.name == "example" and len(camp.runs) == 3
    rep = camp.compare()
    s = rep["runs"][0]["series"]
    assert isinstance(s["measured"], np.ndarray)
    assert s["measured"].shape == (len(rep["channels"]), len(s["t_s"]))
    got = lists(rep)
    got["manifest"] = expected["manifest"]
    assert got == expected


def test_campaign_errors(tmp_path):
    f = tmp_path / "c.ron"
    f.write_text("(name: \"x\", runs: [(id: \"a\", data: \"a.csv\", wind_mps: fast)])")
    with pytest.raises(flutterlab.ScenarioError, match=str(f)):
        flutterlab.Campaign.load(f)


def test_read_rig_csv_and_its_repairs(tmp_path, root):
    src = root / "campaigns" / "example" / "v00_case1_r0.csv"
    t = flutterlab.read_rig_csv(src)
    assert t.repairs["filled_samples"] == 0 and t.repairs["text"] == "no repairs"
    assert t.lasers.shape == (len(t), 4) and t.flaps.shape == (len(t), 8)
    assert np.array_equal(t.lasers, t.lasers_mm * 1e-3)
    # blank two values of L2 in one column: filled, reported at their line
    lines = src.read_text().splitlines()
    header = lines[0].split(",")
    k = header.index("L2_mm")
    for i in (10, 11):
        cells = lines[i].split(",")
        cells[k] = ""
        lines[i] = ",".join(cells)
    f = tmp_path / "gap.csv"
    f.write_text("\n".join(lines) + "\n")
    g = flutterlab.read_rig_csv(f)
    assert g.repairs["filled_samples"] == 2
    assert g.repairs["gaps"] == [{"column": "L2_mm", "first_line": 11, "n_samples": 2}]
    # linear fill between the neighbours
    a, b = t.lasers_mm[8, 1], t.lasers_mm[11, 1]
    assert g.lasers_mm[9, 1] == pytest.approx(a + (b - a) / 3, rel=1e-12, abs=1e-12)
    assert g.lasers_mm[10, 1] == pytest.approx(a + 2 * (b - a) / 3, rel=1e-12, abs=1e-12)
    assert np.array_equal(np.delete(g.lasers_mm, [9, 10], axis=0),
                          np.delete(t.lasers_mm, [9, 10], axis=0))
    with pytest.raises(flutterlab.ScenarioError):
        flutterlab.read_rig_csv(f, max_gap_samples=1)


def test_ctrl_c_stops_diagnose(root, ctrl_c):
    import time

    camp = flutterlab.Campaign.load(root / "campaigns" / "example" / "campaign.ron")
    t0 = time.perf_counter()
    ctrl_c(0.3)
    with pytest.raises(KeyboardInterrupt):
        camp.diagnose()
    assert time.perf_counter() - t0 < 30.0
