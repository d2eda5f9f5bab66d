"""Type stubs of flutterlab._native, the Rust extension (PyO3, abi3). Use the classes of the
``flutterlab`` package; this module is their implementation."""

from typing import Any, Dict, List, Optional, Tuple

__version__: str

class FlutterlabError(Exception):
    """Base class of flutterlab's errors."""

class ScenarioError(FlutterlabError):
    """A scenario, override or manifest that does not load: ``file:line:column: field: message``."""

class RunError(FlutterlabError):
    """A run that could not start, or whose recording could not be written; ``exit_code`` is
    the one ``flutterlab run`` would exit with."""
    exit_code: int

class BoardInputs:
    """What the control board sees at one tick (the C ABI's ``FlBoardInputs``)."""
    @property
    def tick(self) -> int:
        """Index of this tick (0 at the first ``step`` of a run)."""
    @property
    def t_s(self) -> float:
        """Time of this tick, s."""
    @property
    def lasers_mm(self) -> Tuple[float, float, float, float]:
        """Laser readings L1..L4, mm, positive down."""
    @property
    def h_m(self) -> float:
        """Heave derived from the lasers (Eq 5.2), m, positive down."""
    @property
    def alpha_rad(self) -> float:
        """Pitch derived from the lasers, rad, positive nose-up."""
    @property
    def beta_rad(self) -> float:
        """Roll derived from the lasers, rad, positive when side B goes down."""
    @property
    def local_heave_m(self) -> Tuple[float, float, float, float]:
        """Local heave of sections S1..S4 (h + y_j beta), m, positive down."""
    @property
    def flap_angle_rad(self) -> Tuple[float, ...]:
        """Encoder flap angles, rad, l1..l4, t1..t4."""
    @property
    def motor_current_a(self) -> Tuple[float, ...]:
        """Motor currents, A, l1..l4, t1..t4."""
    @property
    def wind_mps(self) -> float:
        """Pitot wind speed, m/s."""
    def report_trigger(self, laser: int) -> None:
        """Report that the law switched on at this tick because laser ``laser`` (0-based)
        exceeded a threshold (records a ``control_trigger`` event)."""

class NativeScenario:
    @staticmethod
    def load(path: str, overrides: List[str] = ...) -> "NativeScenario": ...
    @staticmethod
    def from_text(text: str, name: str = ..., overrides: List[str] = ...) -> "NativeScenario": ...
    def with_overrides(self, more: List[str]) -> "NativeScenario": ...
    @property
    def file(self) -> str: ...
    @property
    def text(self) -> str: ...
    @property
    def overrides(self) -> List[str]: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def control_period_s(self) -> float: ...
    @property
    def record_period_s(self) -> float: ...
    @property
    def base_step_s(self) -> float: ...
    @property
    def seed(self) -> int: ...
    def to_ron(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def run(self, duration_s: Optional[float] = ..., record: Optional[str] = ...,
            rrd: Optional[str] = ..., controller: Any = ...,
            setpoint_limit_deg: float = ...) -> Dict[str, Any]: ...
    def flutter(self, method: str = ..., drop: List[str] = ...) -> Dict[str, Any]: ...
    def vg(self, u_min: float, u_max: float, n: int, drop: List[str] = ...) -> Dict[str, Any]: ...

def read_recording(path: str) -> Dict[str, Any]: ...
def read_rig_csv(path: str, max_gap_samples: int = ...) -> Dict[str, Any]: ...
def has_rerun() -> bool: ...
def campaign_info(path: str) -> Dict[str, Any]: ...
def compare(path: str, decimation: int = ..., eigen: bool = ...) -> Dict[str, Any]: ...
def diagnose(path: str, candidates: List[str] = ...) -> Dict[str, Any]: ...
def fit(path: str, effects: List[str], out: Optional[str] = ...) -> Dict[str, Any]: ...
def sweep(sc: NativeScenario, axes: List[Tuple[str, List[str]]],
          metrics: Optional[List[str]] = ..., flutter: Optional[Tuple[str, List[str], bool]] = ...,
          seeds: List[int] = ..., threads: Optional[int] = ...) -> Dict[str, List[Any]]: ...
