#!/usr/bin/env python3
"""Each first-step refit's share of the calibrated excess, held out and in the fit, with and
without the top wind speed: a rough estimate from the runs' residual ratios of a folder of
`flutterlab diagnose --json` outputs (campaigns held out by wind speed).

Usage: scripts/held_out_without_top.py DIAGNOSES...

Per run the JSON gives only √(mean r²) over the noise (`runs[].heldout_ratio`,
`runs[].train_ratio`), not its sample count, so every run is weighed alike: a run's excess
is ratio² − 1 (1: the noise). The share is Σ (ratio_ref² − ratio²) / Σ (ratio_ref² − 1)
over the runs kept, with the calibrated baseline (`ladder[1]`) as the reference. Where the
runs differ in length or channels the estimate departs from the diagnosis's own share
(printed beside it as `rep`).
"""

import glob
import json
import os
import re
import sys


def wind(run_id):
    return float(re.search(r"_v(\d+\.\d+)_", run_id).group(1))


def share(refit, ref, key, skip_top):
    base = {r["id"]: r[key] for r in ref["runs"]}
    top = max(wind(r["id"]) for r in ref["runs"])
    num = den = 0.0
    for r in refit["runs"]:
        if skip_top and wind(r["id"]) == top:
            continue
        a, b = base[r["id"]] ** 2, r[key] ** 2
        num += a - b
        den += a - 1.0
    return num / den if den > 0 else float("nan")


def main(dirs):
    for d in dirs:
        print("==", d)
        for f in sorted(glob.glob(os.path.join(d, "*.json"))):
            diag = json.load(open(f))
            ref = diag["ladder"][1]
            print(os.path.basename(f)[:-5], "found:", diag["found_effects"])
            for m in diag["refits"]:
                if len(m["effects"]) != 1:
                    continue
                c = m.get("consistency") or {}
                print(
                    "   %-20s held out %4.0f %% (rep %4.0f %%), without the top %4.0f %%; "
                    "fit %4.0f %%, without the top %4.0f %%; groups improved %s/%s"
                    % (
                        m["label"][2:],
                        100 * share(m, ref, "heldout_ratio", False),
                        100 * m["explained_share"],
                        100 * share(m, ref, "heldout_ratio", True),
                        100 * share(m, ref, "train_ratio", False),
                        100 * share(m, ref, "train_ratio", True),
                        c.get("improved", "–"),
                        c.get("groups", "–"),
                    )
                )


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
