"""The classes and functions of the ``flutterlab`` package (see docs/python.md)."""

from __future__ import annotations

import math
import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from ._native import FlutterlabError, RunError

PathLike = Union[str, "os.PathLike[str]"]

#: Flap order of every 8-column array: leading l1..l4, then trailing t1..t4 (S1..S4).
FLAP_NAMES: Tuple[str, ...] = (
    "flap_l1", "flap_l2", "flap_l3", "flap_l4", "flap_t1", "flap_t2", "flap_t3", "flap_t4",
)


class ControllerError(RunError):
    """The controller stopped the run: a Python controller raised, returned something that
    is not 8 finite set-points, or a set-point beyond ``setpoint_limit_deg`` (or a plugin
    faulted). The run ended at that tick and its recording, if one was asked for, is complete
    and readable.

    Attributes: ``tick`` (0-based count of control ticks, or None for a plugin), ``t_s``
    (time of the tick, s), ``run`` (the :class:`Run` up to the fault), ``recording`` (its
    path or None). The exception the controller raised, if any, is ``__cause__``.
    """

    def __init__(self, message: str, *, tick: Optional[int], t_s: Optional[float],
                 run: "Run"):
        super().__init__(message)
        self.tick = tick
        self.t_s = t_s
        self.run = run
        self.recording = run.recording


def ron_value(value: Any) -> str:
    """The RON text of a Python value, as an override takes it.

    ``bool`` -> ``true``/``false``; ``int`` -> ``12``; ``float`` (and numpy scalars) ->
    the shortest text that reads back to the same number (``0.1``, ``1e-05``); ``None`` ->
    ``None``; ``list`` -> ``[a, b]``; ``tuple`` -> ``(a, b)``; ``str`` -> itself, as RON
    text (``"RadPerRad(1.5)"``, ``"Preset(Table10_2)"``; a RON string needs its own quotes:
    ``'"run 1"'``).
    """
    if isinstance(value, (bool, np.bool_)):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{v} is not a finite number (RON has no inf/nan)")
        return repr(v)
    if value is None:
        return "None"
    if isinstance(value, str):
        return value
    if isinstance(value, list):
        return "[" + ", ".join(ron_value(v) for v in value) + "]"
    if isinstance(value, tuple):
        return "(" + ", ".join(ron_value(v) for v in value) + ")"
    if isinstance(value, np.ndarray):
        return ron_value(value.tolist())
    raise TypeError(f"cannot write a {type(value).__name__} as a RON value")


def _overrides(set: Optional[Mapping[str, Any]]) -> List[str]:
    if set is None:
        return []
    if not isinstance(set, Mapping):
        raise TypeError("set: expected a dict {\"path\": value}")
    return [f"{path}={ron_value(v)}" for path, v in set.items()]


class Run:
    """A run's series (numpy arrays, SI units, one row per recording tick, 200 Hz by
    default), its events and its summary.

    Columns (n frames): ``t`` s; ``step`` (engine base steps); true deck state ``h`` m,
    ``alpha`` rad, ``beta`` rad and rates ``h_dot`` m/s, ``alpha_dot``, ``beta_dot`` rad/s;
    ``lasers`` (n, 4) m and ``lasers_mm`` (n, 4) mm as recorded, positive down; the board's
    derived ``derived_h`` m, ``derived_alpha``, ``derived_beta`` rad, ``local_heave`` (n, 4) m;
    flaps (n, 8), order :data:`FLAP_NAMES`: ``flaps`` true angle rad, ``flap_setpoints`` rad,
    ``encoders`` measured angle rad, ``flap_rates`` rad/s, ``currents`` A, ``voltages`` V;
    wind ``wind`` mean m/s, ``pitot`` m/s, ``wind_sections`` (n, 4) m/s.

    ``summary`` is the ``flutterlab run --json`` object (peaks, verdict, classification,
    metrics, ``stop_reason``, ``stop_kind``); ``events`` a list of dicts (``step``, ``t_s``,
    ``kind``, ``text``); ``recording`` the MCAP path or None.
    """

    _ARRAYS = (
        "t", "step", "h", "alpha", "beta", "h_dot", "alpha_dot", "beta_dot", "lasers",
        "lasers_mm", "derived_h", "derived_alpha", "derived_beta", "local_heave", "flaps",
        "flap_setpoints", "encoders", "flap_rates", "currents", "voltages", "wind", "pitot",
        "wind_sections",
    )

    t: np.ndarray
    step: np.ndarray
    h: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    h_dot: np.ndarray
    alpha_dot: np.ndarray
    beta_dot: np.ndarray
    lasers: np.ndarray
    lasers_mm: np.ndarray
    derived_h: np.ndarray
    derived_alpha: np.ndarray
    derived_beta: np.ndarray
    local_heave: np.ndarray
    flaps: np.ndarray
    flap_setpoints: np.ndarray
    encoders: np.ndarray
    flap_rates: np.ndarray
    currents: np.ndarray
    voltages: np.ndarray
    wind: np.ndarray
    pitot: np.ndarray
    wind_sections: np.ndarray

    def __init__(self, d: Dict[str, Any]):
        for k in self._ARRAYS:
            a = d[k]
            a.flags.writeable = False
            setattr(self, k, a)
        self.events: List[Dict[str, Any]] = d["events"]
        self.summary: Dict[str, Any] = d["summary"]
        self.scenario: str = d["scenario"]
        self.recording: Optional[str] = d["recording"]
        self.step_s: float = d["step_s"]
        #: For a run read from a file: whether the file was complete.
        self.complete: bool = d.get("complete", True)

    @property
    def completed(self) -> bool:
        """Whether the run went to its end (``summary["completed"]``)."""
        return bool(self.summary and self.summary.get("completed"))

    @property
    def stop_reason(self) -> str:
        """Why the run ended (``summary["stop_reason"]``)."""
        return (self.summary or {}).get("stop_reason", "unknown (no summary)")

    def __len__(self) -> int:
        return len(self.t)

    def __repr__(self) -> str:
        dur = self.t[-1] if len(self.t) else 0.0
        return (f"Run({self.scenario!r}: {len(self.t)} frames, {dur:.3f} s, "
                f"{self.stop_reason})")

    def to_pandas(self):
        """A pandas DataFrame indexed by ``t`` (s): one column per scalar series, and the
        array series split (``laser_L1`` .. ``laser_L4`` m, ``flap_l1`` .. ``flap_t4`` rad,
        ``setpoint_l1`` .., ``encoder_l1`` .., ``rate_l1`` .., ``current_l1`` .. A,
        ``voltage_l1`` .. V, ``local_heave_S1`` .. m, ``wind_S1`` .. m/s). Needs pandas."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("Run.to_pandas needs pandas: pip install pandas") from e
        cols: Dict[str, np.ndarray] = {}
        for k in ("step", "h", "alpha", "beta", "h_dot", "alpha_dot", "beta_dot",
                  "derived_h", "derived_alpha", "derived_beta", "wind", "pitot"):
            cols[k] = getattr(self, k)
        for j in range(4):
            cols[f"laser_L{j + 1}"] = self.lasers[:, j]
        for j in range(4):
            cols[f"local_heave_S{j + 1}"] = self.local_heave[:, j]
        for j in range(4):
            cols[f"wind_S{j + 1}"] = self.wind_sections[:, j]
        for prefix, arr in (("flap", self.flaps), ("setpoint", self.flap_setpoints),
                            ("encoder", self.encoders), ("rate", self.flap_rates),
                            ("current", self.currents), ("voltage", self.voltages)):
            for i, name in enumerate(FLAP_NAMES):
                cols[f"{prefix}_{name[5:]}"] = arr[:, i]
        return pd.DataFrame(cols, index=pd.Index(self.t, name="t"))


def _run_from(d: Dict[str, Any]) -> Run:
    run = Run(d)
    fault = d.get("fault")
    if d.get("interrupted"):
        raise KeyboardInterrupt(
            f"interrupted at t = {run.t[-1] if len(run.t) else 0.0:.4f} s"
            + (f"; the recording {run.recording} is complete up to there"
               if run.recording else ""))
    if fault is not None:
        err = ControllerError(fault["message"], tick=fault["tick"], t_s=fault["t_s"], run=run)
        exc = fault.get("exception")
        if exc is not None:
            raise err from exc
        raise err
    kind = (run.summary or {}).get("stop_kind")
    if kind in ("component_fault", "hang"):
        raise ControllerError(run.stop_reason, tick=None, t_s=None, run=run)
    return run


class Scenario:
    """A scenario file with overrides; immutable apart from :meth:`set`.

    ``Scenario.load(path, set={"path": value})`` reads a RON scenario as ``flutterlab run``
    does, with each item of ``set`` applied like ``--set path=value`` (values through
    :func:`ron_value`). A bad file or override raises :class:`ScenarioError` with the CLI's
    message, ``file:line:column: field path: message``.
    """

    def __init__(self, native: "_native.NativeScenario"):
        self._n = native

    @classmethod
    def load(cls, path: PathLike, set: Optional[Mapping[str, Any]] = None) -> "Scenario":
        """Read the scenario file ``path`` and apply the overrides ``set``."""
        return cls(_native.NativeScenario.load(os.fspath(path), _overrides(set)))

    @classmethod
    def from_ron(cls, text: str, name: str = "<string>",
                 set: Optional[Mapping[str, Any]] = None) -> "Scenario":
        """A scenario from RON text (``name`` stands for the file in messages)."""
        return cls(_native.NativeScenario.from_text(text, name, _overrides(set)))

    def set(self, path: str, value: Any) -> "Scenario":
        """Override one field (``path`` as ``--set``, ``value`` through :func:`ron_value`);
        validated at once. Returns the scenario itself, so calls chain."""
        self._n = self._n.with_overrides([f"{path}={ron_value(value)}"])
        return self

    def with_set(self, set: Mapping[str, Any]) -> "Scenario":
        """A new scenario with these overrides after the present ones (this one unchanged)."""
        return Scenario(self._n.with_overrides(_overrides(set)))

    def copy(self) -> "Scenario":
        """An independent copy."""
        return Scenario(self._n.with_overrides([]))

    @property
    def name(self) -> str:
        """The scenario's ``name`` (also the recording's file stem)."""
        return self._n.name

    @property
    def description(self) -> str:
        return self._n.description

    @property
    def file(self) -> str:
        """The file it was read from."""
        return self._n.file

    @property
    def overrides(self) -> List[str]:
        """The overrides applied, ``path=value`` (RON), in order."""
        return list(self._n.overrides)

    @property
    def duration_s(self) -> float:
        """``run.duration_s``, s."""
        return self._n.duration_s

    @property
    def control_period_s(self) -> float:
        """The control tick, s (``run.engine.control_period_s``; 0.005 s on the rig)."""
        return self._n.control_period_s

    @property
    def record_period_s(self) -> float:
        """Period of the recorded frames, s."""
        return self._n.record_period_s

    @property
    def seed(self) -> int:
        """``run.seed``."""
        return self._n.seed

    def to_ron(self) -> str:
        """The effective scenario (file plus overrides) as RON text; ``Scenario.from_ron``
        reads it back to the same scenario."""
        return self._n.to_ron()

    def to_dict(self) -> Dict[str, Any]:
        """The effective scenario as plain Python data (its serde form)."""
        return self._n.to_dict()

    def run(self, duration_s: Optional[float] = None, record: Optional[PathLike] = None,
            rrd: Optional[PathLike] = None, controller: Any = None,
            setpoint_limit_deg: float = 30.0) -> Run:
        """Run the scenario in the time domain (the engine of ``flutterlab run``).

        ``duration_s`` (s) replaces ``run.duration_s``; ``record`` writes the MCAP recording
        to this file (the bytes ``flutterlab run`` writes for the same scenario);
        ``rrd`` also streams to a Rerun ``.rrd`` file (builds with the ``rerun`` feature
        only, see :func:`has_rerun`).

        ``controller``: an object whose ``step(inputs)`` is called at every control tick
        with a :class:`BoardInputs` and returns 8 set-points in rad (l1..l4, t1..t4); its
        ``reset()``, if any, is called before the run. An exception, a NaN or a set-point
        beyond ``setpoint_limit_deg`` stops the run at that tick and raises
        :class:`ControllerError` (the recording stays readable).

        The GIL is released while the engine runs; Ctrl-C stops the run at its next step
        (the recording is finalized) and raises KeyboardInterrupt.
        """
        d = self._n.run(
            duration_s=duration_s,
            record=None if record is None else os.fspath(record),
            rrd=None if rrd is None else os.fspath(rrd),
            controller=controller,
            setpoint_limit_deg=setpoint_limit_deg,
        )
        return _run_from(d)

    def flutter(self, method: str = "theodorsen", drop: Sequence[str] = ()) -> Dict[str, Any]:
        """Frequency-domain flutter analysis (``flutterlab flutter --json``): a dict with
        ``flutter_speed_mps`` (None when none found), ``flutter_frequency_rad_s``,
        ``divergence_speed_mps``, ``first_instability``, ``critical_speed_mps``, phases,
        ``notes``; ``method`` is ``"theodorsen"``, ``"eigen"`` (adds ``vg``) or ``"selberg"``;
        ``drop`` zeroes derivatives (``["H4", "A4"]``)."""
        return self._n.flutter(method, list(drop))

    def vg(self, speeds: Iterable[float], drop: Sequence[str] = ()) -> Dict[str, Any]:
        """The eigen V–g table of the linearized time-domain model with the scenario's flap
        law (ideal actuators, Padé delays) at evenly spaced ``speeds`` (m/s, e.g.
        ``np.linspace(0, 20, 41)``).

        Returns ``speed_mps`` (n,), ``modes`` (names), ``omega_rad_s``, ``frequency_hz``,
        ``damped_rad_s``, ``damping_ratio``, ``real_s`` (n, modes), ``max_real_s`` (n,) and
        ``critical`` (the lowest instability in range: dict or None)."""
        u = np.asarray(list(speeds), dtype=float)
        if u.ndim != 1 or len(u) < 2:
            raise ValueError("speeds: give at least two speeds, m/s")
        step = (u[-1] - u[0]) / (len(u) - 1)
        if not np.allclose(np.diff(u), step, rtol=1e-9, atol=1e-12):
            raise ValueError("speeds must be evenly spaced (np.linspace), m/s")
        r = self._n.vg(float(u[0]), float(u[-1]), len(u), list(drop))
        rows = r["rows"]
        modes = r["modes"]
        def grid(key: str) -> np.ndarray:
            return np.array([[row["modes"][k][key] for k in range(len(modes))] for row in rows],
                            dtype=float)
        omega = grid("omega_rad_s")
        return {
            "speed_mps": np.array([row["speed_mps"] for row in rows], dtype=float),
            "modes": modes,
            "omega_rad_s": omega,
            "frequency_hz": omega / (2 * np.pi),
            "damped_rad_s": grid("damped_rad_s"),
            "damping_ratio": grid("damping_ratio"),
            "real_s": grid("real_s"),
            "max_real_s": np.array([row["max_real_s"] for row in rows], dtype=float),
            "critical": r["critical"],
        }

    def __repr__(self) -> str:
        return repr(self._n)


def read_recording(path: PathLike) -> Run:
    """Read a recording written by ``flutterlab run`` or :meth:`Scenario.run` (complete or
    cut off) as the same :class:`Run` (``run.complete`` says whether the file was whole;
    its events include the ``abort`` event of a run that stopped early)."""
    d = _native.read_recording(os.fspath(path))
    run = Run(d)
    run.scenario_text = d["scenario_text"]
    run.truncated_reason = d["truncated_reason"]
    return run


class RigTable:
    """A rig CSV table after repair (``flutterlab compare`` reads measurements this way).

    SI columns: ``t`` s, ``lasers`` (n, 4) m, ``flaps`` (n, 8) rad (encoders, l1..t4),
    ``wind`` m/s; in the file's units ``lasers_mm``, ``flaps_deg``. ``repairs``: ``gaps``
    (column, first_line, n_samples), ``rows_dropped``, ``notes``, ``filled_samples``,
    ``text``.
    """

    def __init__(self, d: Dict[str, Any]):
        self.source: str = d["source"]
        self.t: np.ndarray = d["t"]
        self.lasers: np.ndarray = d["lasers"]
        self.lasers_mm: np.ndarray = d["lasers_mm"]
        self.flaps: np.ndarray = d["flaps"]
        self.flaps_deg: np.ndarray = d["flaps_deg"]
        self.wind: np.ndarray = d["wind"]
        self.repairs: Dict[str, Any] = d["repairs"]

    def __len__(self) -> int:
        return len(self.t)

    def to_pandas(self):
        """The repaired table in the file's own columns: ``t_s``, ``L1_mm`` .. ``L4_mm``,
        ``flap_l1_deg`` .. ``flap_t4_deg``, ``wind_mps``."""
        import pandas as pd
        cols: Dict[str, np.ndarray] = {"t_s": self.t}
        for j in range(4):
            cols[f"L{j + 1}_mm"] = self.lasers_mm[:, j]
        for i, n in enumerate(FLAP_NAMES):
            cols[f"{n}_deg"] = self.flaps_deg[:, i]
        cols["wind_mps"] = self.wind
        return pd.DataFrame(cols)

    def __repr__(self) -> str:
        return f"RigTable({self.source!r}: {len(self.t)} rows, {self.repairs['text']})"


def read_rig_csv(path: PathLike, max_gap_samples: int = 10) -> RigTable:
    """Read a rig CSV table, filling gaps of at most ``max_gap_samples`` samples per column
    (longer ones raise :class:`ScenarioError` naming the file and line)."""
    return RigTable(_native.read_rig_csv(os.fspath(path), max_gap_samples))


def has_rerun() -> bool:
    """Whether this build can stream to Rerun (``Scenario.run(rrd=...)``)."""
    return _native.has_rerun()


def _series_to_arrays(report: Dict[str, Any]) -> Dict[str, Any]:
    for run in report.get("runs", []):
        s = run.get("series")
        if s:
            s["t_s"] = np.asarray(s["t_s"], dtype=float)
            s["measured"] = np.asarray(s["measured"], dtype=float)
            s["model"] = np.asarray(s["model"], dtype=float)
    return report


class Campaign:
    """A measurement campaign manifest (RON), validated on load."""

    def __init__(self, path: str, info: Dict[str, Any]):
        self.path = path
        self.info = info

    @classmethod
    def load(cls, path: PathLike) -> "Campaign":
        """Read and validate the manifest; errors raise :class:`ScenarioError`."""
        p = os.fspath(path)
        return cls(p, _native.campaign_info(p))

    @property
    def name(self) -> str:
        return self.info["name"]

    @property
    def runs(self) -> List[Dict[str, Any]]:
        """The runs: ``id``, ``data`` (path), ``scenario`` (path), ``wind_mps``, ``control``."""
        return self.info["runs"]

    def compare(self, decimation: int = 4, eigen: bool = True) -> Dict[str, Any]:
        """Replay every run through the model (``flutterlab compare --json``); each run's
        ``series`` holds numpy arrays: ``t_s`` (n,), ``measured`` and ``model``
        (channels, n) in the channel units (``channels``, ``channel_units``: m, rad)."""
        return _series_to_arrays(_native.compare(self.path, decimation, eigen))

    def diagnose(self, candidates: Optional[Sequence[str]] = None) -> Dict[str, Any]:
        """Rank candidate effects (``flutterlab diagnose --json``); ``candidates``: library
        names (default: the library's continuous effects). Ctrl-C stops it before the next
        replay and raises ``KeyboardInterrupt`` (so do ``compare`` and ``fit``)."""
        return _native.diagnose(self.path, list(candidates or []))

    def fit(self, effects: Sequence[str], out: Optional[PathLike] = None) -> Dict[str, Any]:
        """Fit ``effects`` jointly (``flutterlab fit --json``) and write the extended scenario
        (``out``, default ``<campaign dir>/<scenario>_fitted.ron``) and a manifest beside the
        campaign's; the dict adds their paths, ``scenario`` and ``fitted_manifest``."""
        if not effects:
            raise ValueError("fit: name at least one effect")
        return _native.fit(self.path, list(effects),
                           None if out is None else os.fspath(out))

    def __repr__(self) -> str:
        return f"Campaign({self.name!r}, {len(self.runs)} runs)"


_TEXT_COLUMNS = {"verdict", "first_instability", "status"}


def sweep(sc: Scenario, grid: Mapping[str, Sequence[Any]], *,
          time_domain: Union[bool, Sequence[str], None] = None,
          flutter: Union[str, Mapping[str, Any], None] = None,
          seeds: Sequence[int] = (), threads: Optional[int] = None,
          as_frame: Optional[bool] = None):
    """Run ``sc`` over every combination of the ``grid`` values (the first axis varies
    slowest), as ``flutterlab sweep`` does: in parallel, the same table for any ``threads``.

    ``grid``: ``{"path": values}``; each value through :func:`ron_value`. ``time_domain``:
    True for every summary number, a list of names (``"peak_alpha_deg"``, ``"zeta_alpha"``,
    ... docs/sweeps.md), False for none; default True unless ``flutter`` is given.
    ``flutter``: ``"theodorsen" | "eigen" | "selberg"`` or ``{"method": ..., "drop": [...],
    "divergence": bool}`` adds the flutter columns. ``seeds``: run each point once per seed.

    Returns a pandas DataFrame (a dict of numpy arrays without pandas, or with
    ``as_frame=False``): ``point``, ``seed``, one column per axis holding the values given,
    the outputs (floats, NaN where a point has none; ``completed`` bool; ``verdict``,
    ``first_instability``, ``status`` text). Ctrl-C stops it and raises KeyboardInterrupt.
    """
    if not grid:
        raise ValueError("grid: give at least one axis, {\"path\": [values]}")
    paths = list(grid.keys())
    values = [list(grid[p]) for p in paths]
    for p, v in zip(paths, values):
        if not v:
            raise ValueError(f"grid: axis {p!r} has no values")
    axes = [(p, [ron_value(x) for x in v]) for p, v in zip(paths, values)]
    if time_domain is None:
        time_domain = flutter is None
    metrics: Optional[List[str]]
    if time_domain is True:
        metrics = []
    elif time_domain is False:
        metrics = None
    else:
        metrics = list(time_domain)
    fl: Optional[Tuple[str, List[str], bool]] = None
    if isinstance(flutter, str):
        fl = (flutter, [], True)
    elif flutter is not None:
        fl = (flutter.get("method", "theodorsen"), list(flutter.get("drop", [])),
              bool(flutter.get("divergence", True)))
    t = _native.sweep(sc._n, axes, metrics, fl, [int(s) for s in seeds], threads)
    header: List[str] = t["header"]
    rows: List[List[str]] = t["rows"]
    cols: Dict[str, Any] = {}
    n_axes = len(paths)
    point = np.array([int(r[0]) for r in rows], dtype=np.int64)
    cols["point"] = point
    cols["seed"] = np.array([int(r[1]) for r in rows], dtype=np.uint64)
    # axis values: the point index in mixed radix, the first axis slowest
    sizes = [len(v) for v in values]
    for k, (p, v) in enumerate(zip(paths, values)):
        stride = int(np.prod(sizes[k + 1:])) if k + 1 < n_axes else 1
        idx = (point // stride) % sizes[k]
        picked = [v[i] for i in idx]
        cols[p] = np.asarray(picked) if all(
            isinstance(x, (int, float, np.number)) and not isinstance(x, bool) for x in v
        ) else np.array(picked, dtype=object)
    for j, name in enumerate(header[2 + n_axes:], start=2 + n_axes):
        cells = [r[j] for r in rows]
        if name in _TEXT_COLUMNS:
            cols[name] = np.array(cells, dtype=object)
        elif name == "completed":
            cols[name] = np.array([c == "true" for c in cells], dtype=bool)
        else:
            cols[name] = np.array([float(c) if c != "" else np.nan for c in cells], dtype=float)
    if as_frame is False:
        return cols
    try:
        import pandas as pd
    except ImportError:
        if as_frame:
            raise
        return cols
    return pd.DataFrame(cols)
