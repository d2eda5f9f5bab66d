"""flutterlab from Python: load a SmartBridge scenario, change fields, run it, get numpy arrays.

Units are SI and signs those of docs/conventions.md: heave ``h`` in m (positive down), pitch
``alpha`` and roll ``beta`` in rad, flap angles in rad (order l1..l4, t1..t4), currents in A,
wind in m/s, time in s.

>>> import flutterlab
>>> sc = flutterlab.Scenario.load("scenarios/table14_2_both.ron",
...                               set={"wind.mean_speed.0.speed_mps": 11.0})
>>> run = sc.run(duration_s=2.0)
>>> run.alpha.shape == run.t.shape
True

The full reference with one runnable example per call is docs/python.md.
"""

from __future__ import annotations

from . import _native
from ._native import FlutterlabError, RunError, ScenarioError, BoardInputs
from ._api import (
    Campaign,
    ControllerError,
    RigTable,
    Run,
    Scenario,
    has_rerun,
    read_recording,
    read_rig_csv,
    ron_value,
    sweep,
)

__version__ = _native.__version__

__all__ = [
    "BoardInputs",
    "Campaign",
    "ControllerError",
    "FlutterlabError",
    "RigTable",
    "Run",
    "RunError",
    "Scenario",
    "ScenarioError",
    "has_rerun",
    "read_recording",
    "read_rig_csv",
    "ron_value",
    "sweep",
]
