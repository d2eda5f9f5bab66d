"""`sc.run` against `flutterlab run` (docs/python.md#overhead): the same scenario and
duration, each recording an MCAP file, run in turn for several pairs; prints each pair's
wall-time ratio and their median.

    python scripts/python_run_overhead.py CLI SCENARIO DURATION_S [PAIRS]

CLI is the `flutterlab` binary built with the same profile as the installed module
(`maturin develop --release` and `cargo build --release`)."""
import os, statistics, subprocess, sys, tempfile, time
import flutterlab

cli = sys.argv[1]
scen = sys.argv[2]
dur = float(sys.argv[3])
pairs = int(sys.argv[4]) if len(sys.argv) > 4 else 5
tmp = tempfile.mkdtemp()
sc = flutterlab.Scenario.load(scen)
ratios = []
for i in range(pairs):
    t0 = time.perf_counter()
    subprocess.run([cli, "run", scen, "--quiet", "--out", tmp, "--set", f"run.duration_s={dur}"],
                   check=True, stdout=subprocess.DEVNULL)
    t_cli = time.perf_counter() - t0
    t0 = time.perf_counter()
    run = sc.run(duration_s=dur, record=os.path.join(tmp, "py.mcap"))
    t_py = time.perf_counter() - t0
    ratios.append(t_py / t_cli)
    print(f"pair {i}: cli {t_cli:.3f} s, sc.run {t_py:.3f} s, ratio {t_py / t_cli:.3f}", flush=True)
print(f"{scen} {dur} s: median ratio {statistics.median(ratios):.3f} over {pairs} pairs")
