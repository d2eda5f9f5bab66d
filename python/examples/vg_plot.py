"""V–g diagram of the chapter-10 deck without control (eigen analysis of the linearized
time-domain model), with the flutter speed of Theodorsen's method marked.

    python python/examples/vg_plot.py [OUT_DIR]     # writes OUT_DIR/vg.png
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

sc = flutterlab.Scenario.load(ROOT / "scenarios" / "ch10_case1_none.ron")
vg = sc.vg(np.linspace(0.0, 16.0, 81))
th = sc.flutter("theodorsen")
crit = vg["critical"]

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(9.5, 6.5), sharex=True, layout="constrained")
for k, name in enumerate(vg["modes"]):
    ax1.plot(vg["speed_mps"], vg["frequency_hz"][:, k], color=f"C{k}", label=f"{name} mode")
    ax2.plot(vg["speed_mps"], vg["damping_ratio"][:, k], color=f"C{k}", label=f"{name} mode")
ax2.axhline(0.0, color="k", lw=0.8)
for ax in (ax1, ax2):
    if crit is not None:
        ax.axvline(crit["speed_mps"], color="C3", ls="--", lw=1.2,
                   label=f"eigen: {crit['kind'].lower()} at {crit['speed_mps']:.2f} m/s")
    if th["flutter_speed_mps"] is not None:
        ax.axvline(th["flutter_speed_mps"], color="k", ls=":", lw=1.2,
                   label=f"Theodorsen: flutter at {th['flutter_speed_mps']:.2f} m/s")
    ax.grid(alpha=0.3)
# Flutter is where a mode's damping ratio crosses zero: show the band around zero, so the
# crossing can be read, and say where a strongly damped mode leaves it.
zeta = vg["damping_ratio"]
top = 0.15
ax2.set_ylim(min(-0.05, float(np.nanmin(zeta)) * 1.2), top)
gone = [n for k, n in enumerate(vg["modes"]) if np.nanmax(zeta[:, k]) > top]
if gone:
    ax2.text(0.01, 0.97, f"ζ of the {', '.join(gone)} mode rises above {top} (off the axes)",
             transform=ax2.transAxes, va="top", fontsize=8, color="0.3")
ax1.set_ylabel("frequency |λ|/2π (Hz)")
ax2.set_ylabel("damping ratio ζ = −Re λ/|λ| (–)")
ax2.set_xlabel("mean wind speed U (m/s)")
ax1.set_title(f"V–g diagram: {sc.name} (flaps fixed), eigenvalues of the linearized model")
ax1.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
png = out / "vg.png"
fig.savefig(png, dpi=110)
print(f"wrote {png}: eigen critical {crit}, Theodorsen {th['flutter_speed_mps']}")
