#!/usr/bin/env python3
"""Each first-step refit's share of the calibrated excess, held out with and without the top
wind speed and in the fit, from a folder of `flutterlab diagnose --json` outputs.

Usage: scripts/held_out_without_top.py DIAGNOSES...

The shares are the diagnosis's own (`explained_share`, `explained_share_without_top`,
`explained_share_train`); the groups improved are its sign test's (`consistency`). A refit
the diagnosis accepted at its step is marked `*`.
"""

import glob
import json
import os
import sys


def pct(v):
    return "   –" if v is None else "%4.0f" % (100 * v)


def main(dirs):
    for d in dirs:
        print("==", d)
        print("%-22s %-20s %9s %13s %6s %8s" % ("campaign", "refit", "held out", "without top", "fit", "groups"))
        for f in sorted(glob.glob(os.path.join(d, "*.json"))):
            diag = json.load(open(f))
            name = os.path.basename(f)[:-5]
            first = diag["found_effects"][0] if diag["found_effects"] else None
            for m in diag["refits"]:
                if len(m["effects"]) != 1:
                    continue
                effect = m["label"][2:]
                c = m.get("consistency") or {}
                print(
                    "%-22s %-20s %7s %% %11s %% %4s %% %5s/%s"
                    % (
                        name,
                        effect + (" *" if effect == first else ""),
                        pct(m["explained_share"]),
                        pct(m.get("explained_share_without_top")),
                        pct(m["explained_share_train"]),
                        c.get("improved", "–"),
                        c.get("groups", "–"),
                    )
                )
                name = ""


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
