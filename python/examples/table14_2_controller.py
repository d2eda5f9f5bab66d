"""The built-in Table 14.2 law written as a Python controller.

`scenarios/table14_2_both.ron` runs the seed's triggered pitch control (ch. 14.1.2): every
flap follows the pitch derived from the lasers with an amplitude gain A = 2 and a phase shift
realized as a delay (65 deg leading, 222 deg trailing at the design frequency 12.95 rad/s),
clamped to the 30 deg software limit, switched on when any laser exceeds 40 mm (the law runs
from the start so its delay lines hold the deck's history; the flaps stay at 0 before).

`Table142Law` does the same arithmetic in the same order as the Rust law
(controllers::laws::AmplitudePhase inside Triggered), so a run with it gives the same
recording, byte for byte, as the built-in law (python/tests/test_controller.py checks it).

    python python/examples/table14_2_controller.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import List, Sequence

ROOT = Path(__file__).resolve().parents[2]


class DelayLine:
    """push(x_k) returns x_{k-n}; 0 before n samples (controllers::DelayLine)."""

    def __init__(self, n: int):
        self.buf = [0.0] * n
        self.head = 0

    def push(self, x: float) -> float:
        if not self.buf:
            return x
        out = self.buf[self.head]
        self.buf[self.head] = x
        self.head = (self.head + 1) % len(self.buf)
        return out


def delay_ticks(phase_deg: float, design_omega_rad_s: float, tick_s: float) -> int:
    """The delay realizing a phase at the design frequency, in whole ticks (rounded half
    away from zero, as controllers::delay_ticks)."""
    x = math.radians(phase_deg) / design_omega_rad_s / tick_s
    return int(math.floor(x + 0.5))


class Table142Law:
    """Triggered amplitude-gain / phase-shift pitch control of all flaps (Table 14.2).

    Parameters (attributes, change them between runs): ``gain`` rad/rad, ``phase_leading_deg``
    and ``phase_trailing_deg`` deg at ``design_omega_rad_s`` rad/s, ``threshold_mm`` (trigger,
    mm), ``limit_deg`` (clamp, deg), ``tick_s`` (the scenario's control period, s).
    """

    def __init__(self, gain: float = 2.0, phase_leading_deg: float = 65.0,
                 phase_trailing_deg: float = 222.0, design_omega_rad_s: float = 12.95,
                 threshold_mm: float = 40.0, limit_deg: float = 30.0, tick_s: float = 0.005):
        self.gain = gain
        self.phase_leading_deg = phase_leading_deg
        self.phase_trailing_deg = phase_trailing_deg
        self.design_omega_rad_s = design_omega_rad_s
        self.threshold_mm = threshold_mm
        self.limit_deg = limit_deg
        self.tick_s = tick_s
        self.reset()

    def reset(self) -> None:
        n_l = delay_ticks(self.phase_leading_deg, self.design_omega_rad_s, self.tick_s)
        n_t = delay_ticks(self.phase_trailing_deg, self.design_omega_rad_s, self.tick_s)
        self.lines = [DelayLine(n_l) for _ in range(4)] + [DelayLine(n_t) for _ in range(4)]
        self.limit_rad = math.radians(self.limit_deg)
        self.fired = False

    def step(self, inp) -> List[float]:
        if not self.fired:
            for i, l in enumerate(inp.lasers_mm):
                if abs(l) > self.threshold_mm:
                    self.fired = True
                    inp.report_trigger(i)
                    break
        lim = self.limit_rad
        x = inp.alpha_rad
        out = [max(-lim, min(lim, self.gain * line.push(x))) for line in self.lines]
        return out if self.fired else [0.0] * 8


def main(argv: Sequence[str]) -> int:
    import time

    import flutterlab

    sc = flutterlab.Scenario.load(ROOT / "scenarios" / "table14_2_both.ron")
    law = Table142Law(tick_s=sc.control_period_s)
    t0 = time.perf_counter()
    py = sc.run(controller=law)
    t1 = time.perf_counter()
    builtin = sc.run()
    t2 = time.perf_counter()
    same = all((getattr(py, k) == getattr(builtin, k)).all() for k in ("alpha", "h", "flaps"))
    a = py.summary["classification"]["alpha"]
    # a pitch that no longer oscillates has no damping ratio, only a growth rate
    if a["damping_ratio"] is not None:
        pitch = f"damping ratio {a['damping_ratio']:.3f}"
    elif a["growth_rate_1_s"] is not None:
        pitch = f"not oscillatory, growth rate {a['growth_rate_1_s']:.2f} 1/s"
    else:
        pitch = "neither damping ratio nor growth rate"
    print(f"{sc.name}: Python law {t1 - t0:.3f} s, built-in {t2 - t1:.3f} s; "
          f"identical series: {same}; pitch {a['verdict']}, {pitch}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
