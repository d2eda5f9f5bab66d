"""Loading, overrides, RON round trip and errors as exceptions (with the CLI's text)."""

import pytest

import flutterlab

from helpers import assert_same_run


def test_load_set_and_properties(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "table14_2_both.ron",
                                  set={"wind.mean_speed.0.speed_mps": 11.0})
    assert sc.name == "table14_2_both"
    assert sc.overrides == ["wind.mean_speed.0.speed_mps=11.0"]
    assert sc.control_period_s == 0.005
    d = sc.to_dict()
    assert d["wind"]["mean_speed"][0]["speed_mps"] == 11.0
    sc.set("run.duration_s", 1.5).set("controller.inner.leading.gain", "RadPerRad(1.5)")
    assert sc.duration_s == 1.5
    inner = sc.to_dict()["controller"]["Triggered"]["inner"]["AmplitudePhase"]
    assert inner["leading"]["gain"] == {"RadPerRad": 1.5}


def test_with_set_leaves_the_original(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron")
    other = sc.with_set({"run.duration_s": 0.5})
    assert other.duration_s == 0.5
    assert sc.duration_s != 0.5


def test_ron_round_trip_gives_the_same_run(root):
    sc = flutterlab.Scenario.load(root / "scenarios" / "smartbridge_ch10.ron",
                                  set={"run.duration_s": 0.5, "wind.mean_speed.0.speed_mps": 8.0})
    text = sc.to_ron()
    back = flutterlab.Scenario.from_ron(text, name="round_trip.ron")
    assert back.to_ron() == text
    assert_same_run(sc.run(), back.run())


@pytest.mark.parametrize("spec", [
    "run.duration_s=-1",
    "deck.no_such_field=1.0",
    "wind.mean_speed.0.speed_mps=fast",
])
def test_override_errors_carry_the_cli_text(root, cli, spec):
    path = "scenarios/smartbridge_ch10.ron"
    p = cli("run", path, "--out", "/tmp/flutterlab-pytest-unused", "--set", spec, check=False)
    assert p.returncode == 2
    cli_msg = p.stderr.strip().removeprefix("error: ")
    key, value = spec.split("=", 1)
    with pytest.raises(flutterlab.ScenarioError) as e:
        flutterlab.Scenario.load(root / path, set={key: value})
    assert str(e.value) == cli_msg.replace(path, str(root / path))


def test_file_error_is_located(tmp_path, root):
    text = (root / "scenarios" / "smartbridge_ch10.ron").read_text()
    bad = text.replace("name:", "nmae:", 1)
    f = tmp_path / "bad.ron"
    f.write_text(bad)
    line = next(i for i, l in enumerate(bad.splitlines(), 1) if "nmae:" in l)
    with pytest.raises(flutterlab.ScenarioError) as e:
        flutterlab.Scenario.load(f)
    msg = str(e.value)
    assert msg.startswith(f"{f}:{line}:"), msg
    assert "nmae" in msg
    assert isinstance(e.value, flutterlab.FlutterlabError)


def test_missing_file():
    with pytest.raises(flutterlab.ScenarioError, match="reading the scenario"):
        flutterlab.Scenario.load("no/such/file.ron")


def test_values_to_ron():
    r = flutterlab.ron_value
    assert r(True) == "true" and r(3) == "3" and r(0.1) == "0.1" and r(1e-5) == "1e-05"
    assert r([1.0, 2]) == "[1.0, 2]" and r((1, "A")) == "(1, A)" and r(None) == "None"
    with pytest.raises(ValueError):
        r(float("nan"))
    with pytest.raises(TypeError):
        r(object())
