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

fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
for k, name in enumerate(vg["modes"]):
    ax1.plot(vg["speed_mps"], vg["frequency_hz"][:, k], label=name)
    ax2.plot(vg["speed_mps"], vg["damping_ratio"][:, k], label=name)
ax2.axhline(0.0, color="k", lw=0.8)
for ax in (ax1, ax2):
    if crit is not None:
        ax.axvline(crit["speed_m_s"], color="C3", ls="--", lw=1,
                   label=f"eigen: {crit['kind']} at {crit['speed_m_s']:.2f} m/s")
    if th["flutter_speed_mps"] is not None:
        ax.axvline(th["flutter_speed_mps"], color="k", ls=":", lw=1,
                   label=f"Theodorsen: {th['flutter_speed_mps']:.2f} m/s")
    ax.grid(alpha=0.3)
ax1.set_ylabel("frequency (Hz)")
ax2.set_ylabel("damping ratio ζ (–)")
ax2.set_xlabel("wind speed U (m/s)")
ax1.set_title(f"V–g: {sc.name}")
ax1.legend(fontsize=8)
ax2.legend(fontsize=8, loc="lower left")
fig.tight_layout()
png = out / "vg.png"
fig.savefig(png, dpi=110)
print(f"wrote {png}: eigen critical {crit}, Theodorsen {th['flutter_speed_mps']}")
