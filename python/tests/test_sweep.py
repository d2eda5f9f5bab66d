"""`flutterlab.sweep` against `flutterlab sweep`: same rows, any thread count."""

import csv

import numpy as np
import pytest

import flutterlab

GAINS = [0.0, 0.5, 1.0]
DELAYS = [0.0, 0.1, 0.2]


def sweep_file(tmp_path, root, extra):
    f = tmp_path / "s.ron"
    f.write_text(f"""(
    name: "s",
    base: "{root / 'scenarios' / 'ch10_case2_leading.ron'}",
    set: ["run.duration_s=1.0"],
    points: Grid([
        Values(path: "controller.leading.gain", values: [{', '.join(f'"RadPerRad({g!r})"' for g in GAINS)}]),
        Values(path: "controller.leading.timing.delay_s", values: [{', '.join(f'"{d!r}"' for d in DELAYS)}]),
    ]),
    {extra}
)""")
    return f


def test_flutter_sweep_equals_the_cli(tmp_path, root, cli):
    f = sweep_file(tmp_path, root, "flutter: Some((method: Theodorsen, divergence: false)),")
    cli("sweep", f, "--out", tmp_path / "out", "--no-plots", "--quiet")
    with open(tmp_path / "out" / "s.csv") as fh:
        rows = list(csv.reader(fh))
    sc = flutterlab.Scenario.load(root / "scenarios" / "ch10_case2_leading.ron",
                                  set={"run.duration_s": 1.0})
    grid = {"controller.leading.gain": [f"RadPerRad({g!r})" for g in GAINS],
            "controller.leading.timing.delay_s": DELAYS}
    d = flutterlab.sweep(sc, grid, flutter={"method": "theodorsen", "divergence": False},
                         as_frame=False)
    header = rows[0]
    assert list(d.keys()) == header
    for j, name in enumerate(header[4:], start=4):
        for i, r in enumerate(rows[1:]):
            want = r[j]
            got = d[name][i]
            if name in ("first_instability", "status"):
                assert got == want
            else:
                assert (np.isnan(got) and want == "") or repr(float(got)) == repr(float(want))
    assert list(d["controller.leading.timing.delay_s"]) == DELAYS * len(GAINS)
    assert all(s == "ok" for s in d["status"])


def test_time_domain_sweep_same_for_any_thread_count(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "ch10_case2_leading.ron",
                                  set={"run.duration_s": 1.0})
    grid = {"wind.mean_speed.0.speed_mps": [4.0, 8.0], "controller.leading.timing.delay_s": DELAYS}
    a = flutterlab.sweep(sc, grid, time_domain=["peak_alpha_deg", "verdict"], threads=1,
                         as_frame=False)
    b = flutterlab.sweep(sc, grid, time_domain=["peak_alpha_deg", "verdict"], threads=2,
                         as_frame=False)
    assert a.keys() == b.keys()
    for k in a:
        assert list(a[k]) == list(b[k]), k
    # each point is the single run of the same scenario
    one = sc.with_set({"wind.mean_speed.0.speed_mps": 8.0,
                       "controller.leading.timing.delay_s": 0.1}).run()
    i = [k for k in range(len(a["point"]))
         if a["wind.mean_speed.0.speed_mps"][k] == 8.0
         and a["controller.leading.timing.delay_s"][k] == 0.1][0]
    assert a["peak_alpha_deg"][i] == one.summary["peak_alpha_deg"]
    assert a["verdict"][i] == one.summary["verdict"]


def test_sweep_dataframe(root):
    pd = pytest.importorskip("pandas")
    sc = flutterlab.Scenario.load(root / "scenarios" / "ch10_case1_none.ron")
    df = flutterlab.sweep(sc, {"deck.aero.air_density_kg_m3": [1.2, 1.3]}, flutter="selberg")
    assert isinstance(df, pd.DataFrame)
    assert list(df["deck.aero.air_density_kg_m3"]) == [1.2, 1.3]
    # Selberg's speed falls as the air gets denser
    assert df["flutter_speed_mps"][0] > df["flutter_speed_mps"][1]


def test_bad_axis_is_located(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "ch10_case1_none.ron")
    with pytest.raises(flutterlab.ScenarioError, match="axis 0 `deck.nope`"):
        flutterlab.sweep(sc, {"deck.nope": [1.0]}, flutter="selberg")
