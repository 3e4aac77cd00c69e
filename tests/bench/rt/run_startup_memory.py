#!/usr/bin/python3
"""driftd with the full-size DrifOv head: resident memory against the weights' size, and the
time from start to ready.

Generates the full-size random head of tests/bench/head (run_head_bench.make_weights, the same
seed and shapes; never committed) into --work-dir, writes a config that is config/sim.yaml with
that head (6-joint normalisation stats, policy.builtin.model.threads = --threads), then
--runs times: starts driftd, times it from exec to its "driftd: ready" line and to the first
adopted chunk, samples /proc/PID/status after --settle-s seconds of running (the head has
planned by then), and stops it. The same is done for config/sim-trajectory.yaml (no model):
the difference of the two RSS is what the head costs.

    /usr/bin/python3 tests/bench/rt/run_startup_memory.py --runs 3
"""
import argparse
import json
import os
import subprocess
import struct
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "bench", "head"))

PER_EMBODIMENT = ("state_enc", "action_enc", "decoder")
FIELDS = ("VmRSS", "RssAnon", "RssFile", "RssShmem", "VmHWM", "VmLck")


def status_kib(pid):
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            k, _, v = line.partition(":")
            if k in FIELDS:
                out[k] = int(v.split()[0])
    return out


def loaded_weight_bytes(path):
    """Bytes of the tensors driftd keeps: shared ones whole, per-embodiment ones (first axis
    n_embodiments: state_enc, action_enc, decoder) for one embodiment."""
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
    n_emb = int(header["__metadata__"]["n_embodiments"])
    total = 0
    for name, t in header.items():
        if name == "__metadata__":
            continue
        size = t["data_offsets"][1] - t["data_offsets"][0]
        if name.split(".")[0] in PER_EMBODIMENT:
            size //= n_emb
        total += size
    return total


def write_config(work, threads):
    stats = os.path.join(work, "stats-6dof.json")
    groups = [{"name": "all", "mode": "min_max", "clip": 1.0, "min": [-3.0] * 6,
               "max": [3.0] * 6}]
    with open(stats, "w") as f:
        json.dump({"state": groups, "action": groups}, f)
    with open(os.path.join(ROOT, "config", "sim.yaml")) as f:
        text = f.read()
    weights = os.path.join(work, "head.safetensors")
    text = text.replace("../models/sim-demo/head.safetensors", weights)
    text = text.replace("../models/sim-demo/stats.json", stats)
    text = text.replace("threads: 1", f"threads: {threads}")
    text = text.replace("/driftd-sim\n", "/driftd-fullhead\n")
    path = os.path.join(work, "sim-fullhead.yaml")
    with open(path, "w") as f:
        f.write(text)
    return path, weights


def run_once(driftd, config, settle_s):
    t0 = time.monotonic()
    p = subprocess.Popen([driftd, "--config", config, "--no-status"], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    t_ready = None
    log = []
    for line in p.stdout:
        log.append(line)
        if line.startswith("driftd: ready"):
            t_ready = time.monotonic() - t0
            break
    if t_ready is None:
        p.wait()
        sys.exit(f"driftd --config {config} exited before ready:\n{''.join(log)}")
    time.sleep(settle_s)
    mem = status_kib(p.pid)
    p.terminate()
    p.communicate(timeout=30)
    return t_ready, mem


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--driftd", default=os.path.join(ROOT, "build", "daemon", "driftd"))
    ap.add_argument("--work-dir", default=os.path.join(ROOT, "build", "bench_head"),
                    help="full-size weights (shared with tests/bench/head)")
    ap.add_argument("--threads", type=int, default=2, help="policy.builtin.model.threads")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--settle-s", type=float, default=3.0)
    args = ap.parse_args()
    import run_head_bench
    run_head_bench.make_weights(args.work_dir)
    config, weights = write_config(args.work_dir, args.threads)
    fsize = os.path.getsize(weights)
    wsize = loaded_weight_bytes(weights)
    with open("/proc/loadavg") as f:
        print(f"load average {' '.join(f.read().split()[:3])}; weights {weights}: file "
              f"{fsize / 2**20:.1f} MiB, of which one embodiment's {wsize / 2**20:.1f} MiB")
    rows = []
    for i in range(args.runs):
        for name, cfg in (("full-size head", config),
                          ("trajectory", os.path.join(ROOT, "config", "sim-trajectory.yaml"))):
            t, mem = run_once(args.driftd, cfg, args.settle_s)
            rows.append((name, t, mem))
            print(f"run {i} {name:>15}: ready after {t:6.2f} s; " +
                  ", ".join(f"{k} {v / 1024:.1f} MiB" for k, v in mem.items()), flush=True)
    def med(vals):
        s = sorted(vals)
        return s[len(s) // 2]
    full = [r for r in rows if r[0] == "full-size head"]
    traj = [r for r in rows if r[0] == "trajectory"]
    rss_full = med(r[2]["VmRSS"] for r in full) * 1024
    rss_traj = med(r[2]["VmRSS"] for r in traj) * 1024
    print(f"\nmedian start to ready: full-size head {med(r[1] for r in full):.2f} s, "
          f"trajectory {med(r[1] for r in traj):.2f} s")
    print(f"median RSS: full-size head {rss_full / 2**20:.1f} MiB, trajectory "
          f"{rss_traj / 2**20:.1f} MiB; the head's share {(rss_full - rss_traj) / 2**20:.1f} MiB "
          f"= {(rss_full - rss_traj) / wsize:.2f}x the loaded weights")
    print(f"median peak RSS (VmHWM) of the full-size head run: "
          f"{med(r[2]['VmHWM'] for r in full) / 1024:.1f} MiB")


if __name__ == "__main__":
    main()
