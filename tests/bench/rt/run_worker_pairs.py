#!/usr/bin/python3
"""Does the inference worker disturb the executor? Interleaved driftd pairs.

Runs `driftd --config A` (default config/sim.yaml: the demo head in the builtin worker, same
process as the executor) and `driftd --config B` (default config/sim-trajectory.yaml: the
same robot and executor, chunks from a trajectory file, no model) alternately, --pairs
times, --duration seconds each; the order inside a pair alternates (A B, B A, ...) so that a
slow drift of the machine's load falls on both sides. Each run writes its report JSON; the
script prints per run the overruns, lateness p99 and adoptions, then the sums over all pairs
and their ratio A / B, and the p99 of the pooled lateness histograms.

    /usr/bin/python3 tests/bench/rt/run_worker_pairs.py --pairs 10 --duration 8
    /usr/bin/python3 tests/bench/rt/run_worker_pairs.py --a my-variant.yaml --b config/sim.yaml

driftd needs SCHED_FIFO and mlockall to measure anything meaningful: run as root (or with
LimitRTPRIO / LimitMEMLOCK granted). Benchmark only: the numbers depend on the machine.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))


def run_once(driftd, config, duration, out_dir, tag):
    report = os.path.join(out_dir, tag + ".json")
    log = os.path.join(out_dir, tag + ".log")
    with open(log, "w") as f:
        rc = subprocess.call([driftd, "--config", config, "--duration", str(duration),
                              "--no-status", "--report-json", report],
                             stdout=f, stderr=subprocess.STDOUT, cwd=ROOT)
    if rc != 0 or not os.path.exists(report):
        sys.exit(f"driftd --config {config} failed (exit {rc}); see {log}")
    with open(report) as f:
        d = json.load(f)
    t = d["telemetry"]
    lat = t["lateness_us"]
    return dict(overruns=t["overruns"], p99=lat["p99"], max=lat["max"], ticks=t["ticks"],
                adopted=t["chunks_adopted"], fifo=d["rt"]["sched_fifo"],
                locked=d["rt"]["memory_locked"],
                hist={int(k): v for k, v in lat["histogram"].items()})


def pooled_p99(hists):
    total = {}
    for h in hists:
        for k, v in h.items():
            total[k] = total.get(k, 0) + v
    n = sum(total.values())
    acc = 0
    for k in sorted(total):
        acc += total[k]
        if acc >= 0.99 * n:
            return k + 1  # upper bin edge, like driftd's p99
    return float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--a", default="config/sim.yaml", help="config under test")
    ap.add_argument("--b", default="config/sim-trajectory.yaml", help="reference config")
    ap.add_argument("--pairs", type=int, default=10)
    ap.add_argument("--duration", type=float, default=8.0, help="seconds per run")
    ap.add_argument("--driftd", default=os.path.join(ROOT, "build", "daemon", "driftd"))
    ap.add_argument("--out-dir", default=None, help="keep the reports here")
    args = ap.parse_args()
    out_dir = args.out_dir or tempfile.mkdtemp(prefix="drift-pairs-")
    os.makedirs(out_dir, exist_ok=True)
    with open("/proc/loadavg") as f:
        load0 = f.read().split()[:3]
    print(f"A = {args.a}\nB = {args.b}\n{args.pairs} pairs x {args.duration:g} s, "
          f"load average at start {' '.join(load0)}, reports in {out_dir}")
    print(f"{'pair':>4} {'run':>3} {'overruns':>8} {'p99 us':>7} {'max us':>8} {'adopted':>7}")
    res = {"A": [], "B": []}
    for i in range(args.pairs):
        order = ("A", "B") if i % 2 == 0 else ("B", "A")
        for side in order:
            cfg = args.a if side == "A" else args.b
            r = run_once(args.driftd, cfg, args.duration, out_dir, f"pair{i:02d}-{side}")
            if not (r["fifo"] and r["locked"]):
                print(f"warning: run {side} of pair {i} without SCHED_FIFO or locked memory")
            res[side].append(r)
            print(f"{i:>4} {side:>3} {r['overruns']:>8} {r['p99']:>7} {r['max']:>8.0f} "
                  f"{r['adopted']:>7}", flush=True)
    with open("/proc/loadavg") as f:
        load1 = f.read().split()[:3]
    sa = {k: sum(r[k] for r in res["A"]) for k in ("overruns", "p99", "ticks")}
    sb = {k: sum(r[k] for r in res["B"]) for k in ("overruns", "p99", "ticks")}
    pa = pooled_p99(r["hist"] for r in res["A"])
    pb = pooled_p99(r["hist"] for r in res["B"])

    def ratio(x, y):
        return f"{x / y:.2f}" if y else ("inf" if x else "n/a")

    print(f"\nload average at end {' '.join(load1)}")
    print(f"{'':>22} {'A':>8} {'B':>8} {'A/B':>6}")
    print(f"{'overruns (sum)':>22} {sa['overruns']:>8} {sb['overruns']:>8} "
          f"{ratio(sa['overruns'], sb['overruns']):>6}")
    print(f"{'p99 lateness us (sum)':>22} {sa['p99']:>8} {sb['p99']:>8} "
          f"{ratio(sa['p99'], sb['p99']):>6}")
    print(f"{'pooled p99 us':>22} {pa:>8} {pb:>8} {ratio(pa, pb):>6}")
    print(f"{'ticks':>22} {sa['ticks']:>8} {sb['ticks']:>8}")


if __name__ == "__main__":
    main()
