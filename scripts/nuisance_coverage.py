#!/usr/bin/env python3
"""Coverage of diagnose's calibrated nuisance intervals against a synthetic campaign's truth.

Usage: scripts/nuisance_coverage.py DIAGNOSES DATA

DIAGNOSES holds `flutterlab diagnose … --json` outputs named NAME.json; DATA holds the
campaigns `flutterlab synth` wrote, NAME/truth.ron each (campaigns/testset/README.md). The
eight structural values are compared with the truth's `structure_factors` (factor − 1), air
density and law gain with 0; the law timing has no such truth and is left out. Prints the
misses per campaign and the covered count per value.
"""
import glob
import json
import os
import re
import sys

STRUCTURAL = ['heave_mass', 'pitch_inertia', 'heave_frequency', 'pitch_frequency',
              'heave_damping', 'pitch_damping', 'roll_frequency', 'roll_damping']


def main(diagnoses, data):
    total, covered = {}, {}
    for f in sorted(glob.glob(os.path.join(diagnoses, '*.json'))):
        name = os.path.basename(f)[:-5]
        truth_file = os.path.join(data, name, 'truth.ron')
        if not os.path.exists(truth_file):
            continue
        m = re.search(r'structure_factors: Some\(\(([^)]*)\)\)', open(truth_file).read())
        if not m:
            continue
        factors = [float(x) for x in m.group(1).split(',')]
        truth = {k: factors[i] - 1.0 for i, k in enumerate(STRUCTURAL)}
        truth.update(air_density=0.0, law_gain=0.0)
        misses = []
        for c in json.load(open(f))['calibration']:
            k = c['name']
            if k not in truth:
                continue
            ok = abs(c['theta'] - truth[k]) <= c['ci95']
            total[k] = total.get(k, 0) + 1
            covered[k] = covered.get(k, 0) + ok
            if not ok:
                misses.append(f"{k} {c['theta']:+.4f} ± {c['ci95']:.4f} (truth {truth[k]:+.4f})")
        print(f"{name:24s} misses {len(misses)}: {'; '.join(misses)}")
    print('covered:', ', '.join(f'{k} {covered[k]}/{total[k]}' for k in total),
          f'- total {sum(covered.values())}/{sum(total.values())}')


if __name__ == '__main__':
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
