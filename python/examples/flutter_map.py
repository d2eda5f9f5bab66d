"""Phase × gain flutter map (the seed's Fig 14.1, leading-edge flaps) from `flutterlab.sweep`:
Theodorsen's method at every (gain, phase) point of the Table 14.1 deck with pitch-input
control of the leading flaps, the phase realized as a delay at 12.95 rad/s.

    python python/examples/flutter_map.py [OUT_DIR]     # writes OUT_DIR/flutter_map.png

The same grid as sweeps/fig14_1_leading.ron (gain 0–2 rad/rad in 11 steps, phase 0–360 deg in
25 steps); grey cells: no flutter found.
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

sc = flutterlab.Scenario.load(ROOT / "scenarios" / "table14_2_leading.ron")
gains = np.linspace(0.0, 2.0, 11)
phases = np.linspace(0.0, 360.0, 25)
df = flutterlab.sweep(
    sc,
    {
        "controller.inner.leading.gain": [f"RadPerRad({float(g)!r})" for g in gains],
        "controller.inner.leading.timing": [
            f"Phase(phase_deg: {float(p)!r}, design_omega_rad_s: 12.95)" for p in phases],
    },
    flutter={"method": "theodorsen", "divergence": False},
)
u = np.asarray(df["flutter_speed_mps"], dtype=float).reshape(len(gains), len(phases))

fig, ax = plt.subplots(figsize=(9, 5.4), layout="constrained")
masked = np.ma.masked_invalid(u)
cmap = plt.get_cmap("viridis").copy()
cmap.set_bad("0.8")
dp, dg = phases[1] - phases[0], gains[1] - gains[0]
im = ax.imshow(masked, origin="lower", aspect="auto", cmap=cmap,
               extent=[phases[0] - dp / 2, phases[-1] + dp / 2, gains[0] - dg / 2,
                       gains[-1] + dg / 2])
fig.colorbar(im, ax=ax, label="flutter speed (m/s)")
ax.set_xlabel("phase shift at 12.95 rad/s (deg)")
ax.set_ylabel("amplitude gain A (rad/rad)")
best = np.nanargmax(u)
gi, pi = np.unravel_index(best, u.shape)
ax.plot(phases[pi], gains[gi], "r*", ms=12,
        label=f"highest: {u[gi, pi]:.2f} m/s at A = {gains[gi]:.1f}, φ = {phases[pi]:.0f}°")
ax.plot([], [], "s", color="0.8", ms=9, label="no flutter found by Theodorsen's method")
ax.set_title(f"Fig 14.1 (leading flaps, Table 14.1 deck): flutter speed over gain and phase; "
             f"uncontrolled (A = 0) {u[0, 0]:.2f} m/s", fontsize=10)
ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=8, frameon=False)
png = out / "flutter_map.png"
fig.savefig(png, dpi=110)
print(f"wrote {png}: {np.isfinite(u).sum()} of {u.size} points flutter; "
      f"highest {u[gi, pi]:.2f} m/s")
