"""Quickstart: run the Table 14.2 controlled deck and plot its pitch and flaps.

    pip install ./python matplotlib
    python python/examples/quickstart.py [OUT_DIR]

Loads scenarios/table14_2_both.ron (Table 14.1 structure, flat-plate aerodynamics, triggered
pitch control of all flaps, released from a 45 mm pull-up of the upwind edge) at 11.5 m/s
and, for comparison, the same deck with the flaps held at 0; runs 10 s of each and writes
OUT_DIR/quickstart.png (default out/python) with the pitch of both runs and the controlled
run's flap angles.
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import flutterlab

ROOT = Path(__file__).resolve().parents[2]
out = Path(sys.argv[1] if len(sys.argv) > 1 else "out/python")
out.mkdir(parents=True, exist_ok=True)

sc = flutterlab.Scenario.load(ROOT / "scenarios" / "table14_2_both.ron",
                              set={"run.duration_s": 10.0})
controlled = sc.run()
fixed = sc.with_set({"controller": "Fixed(())"}).run()

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
ax1.plot(fixed.t, np.degrees(fixed.alpha), color="0.6", lw=1, label="flaps fixed at 0")
ax1.plot(controlled.t, np.degrees(controlled.alpha), color="C0", lw=1.2,
         label="Table 14.2 control")
ax1.set_ylabel("pitch α (deg)")
ax1.set_title(f"{sc.name}: 11.5 m/s, released from 45 mm "
              f"(controlled: {controlled.summary['verdict']}, fixed: {fixed.summary['verdict']})")
ax1.legend(loc="upper right")
ax1.grid(alpha=0.3)
# The law sets every leading flap alike and every trailing flap alike: one line per group
# when its four flaps move together (otherwise one line per flap).
names = [n[5:] for n in flutterlab._api.FLAP_NAMES]
for group, cols, color in (("leading", range(0, 4), "C1"), ("trailing", range(4, 8), "C2")):
    flaps = np.degrees(controlled.flaps[:, list(cols)])
    if np.array_equal(flaps, np.repeat(flaps[:, :1], flaps.shape[1], axis=1)):
        ax2.plot(controlled.t, flaps[:, 0], lw=1, color=color,
                 label=f"{group} {names[cols[0]]}–{names[cols[-1]]} (all four alike)")
    else:
        for j, i in enumerate(cols):
            ax2.plot(controlled.t, flaps[:, j], lw=0.9, color=color, alpha=1 - 0.2 * j,
                     label=f"{group} {names[i]}")
ax2.set_ylabel("flap angle, controlled run (deg)")
ax2.set_xlabel("t (s)")
ax2.legend(fontsize=8, loc="upper right")
ax2.grid(alpha=0.3)
fig.tight_layout()
png = out / "quickstart.png"
fig.savefig(png, dpi=110)
print(f"wrote {png}: peak pitch {controlled.summary['peak_alpha_deg']:.2f} deg controlled, "
      f"{fixed.summary['peak_alpha_deg']:.2f} deg fixed")
