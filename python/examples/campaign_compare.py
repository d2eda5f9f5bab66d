"""Compare a measurement campaign with the model: campaigns/example (three ch. 10.1 style
releases) replayed through the model, measured against model pitch and heave per run.

    python python/examples/campaign_compare.py [OUT_DIR]   # writes OUT_DIR/campaign_compare.png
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

camp = flutterlab.Campaign.load(ROOT / "campaigns" / "example" / "campaign.ron")
rep = camp.compare()
chans = rep["channels"]
ia, ih = chans.index("alpha"), chans.index("h")

runs = rep["runs"]
fig, axes = plt.subplots(len(runs), 2, figsize=(11, 2.6 * len(runs) + 0.6), squeeze=False,
                         layout="constrained")
panels = ((ia, 180 / np.pi, "pitch α", "deg"), (ih, 1e3, "heave h", "mm, + down"))
for row, r in zip(axes, runs):
    s = r["series"]
    fits = {c["name"]: c for c in r["channels"]}
    for ax, (k, scale, label, unit) in zip(row, panels):
        name = chans[k]
        # measured wide and light underneath, the model thin on top: both stay visible
        # where they agree
        ax.plot(s["t_s"], s["measured"][k] * scale, color="0.65", lw=2.2, label="measured")
        ax.plot(s["t_s"], s["model"][k] * scale, color="C0", lw=0.9, label="model")
        fit = fits[name].get("fit_pct")
        ax.set_title(f"{r['id']} ({r['wind_mps']} m/s, {r['control']}): {label}"
                     + (f", fit {fit:.1f} %" if fit is not None else ""), fontsize=9)
        ax.set_ylabel(f"{label} ({unit})")
        ax.grid(alpha=0.3)
for ax in axes[-1]:
    ax.set_xlabel("t (s)")
handles, labels = axes[0][0].get_legend_handles_labels()
fig.legend(handles, labels, loc="outside lower center", ncol=2, fontsize=8)
fig.suptitle(f"campaign {rep['campaign']}: " + (rep["findings"][0]["sentence"]
             if rep["findings"] else "no findings"), fontsize=9)
png = out / "campaign_compare.png"
fig.savefig(png, dpi=110)
print(f"wrote {png}: at the noise ceiling everywhere: {rep['at_ceiling_everywhere']}")
