#!/usr/bin/python3
"""Closed-loop evaluation of the handoff strategies through driftd on the MuJoCo pick-and-place
scene (docs/evaluation.md, "MuJoCo"): one driftd process per episode (--jobs in parallel), each
with an exact injected delay (inject_latency sim_steps: lock-step, independent of the machine's
speed), --sim-speed max, no cameras, recording autostart; the metrics come from the episode's
MCAP (tools/research/mujoco_metrics.py), which is deleted afterwards.

Episode e of every cell uses MuJoCo seed --seed-base + e (the same cube poses for every
strategy) and the head of training seed e % 3. Episodes run index-major (every cell gets its
e-th episode before any gets its e+1-th), each finished one is appended to episodes.csv at once,
and a rerun skips the episodes already there: a run cut short leaves balanced cells.

    /usr/bin/python3 tools/research/eval_mujoco.py --heads data/mujoco_heads \\
        --base-config config/mujoco-pick-head.yaml --out results/mujoco_eval --episodes 51
    /usr/bin/python3 tools/research/eval_mujoco.py --out results/mujoco_eval --report-only \\
        --benchmarks BENCHMARKS.md        # tables from episodes.csv, section between markers

Grids (--grid, comma separated): main (the DrifOv heads: 6 strategies x delays), objectives
(the MSE and self-neighbour heads: prefix_copy and replace x delays), horizon (synchronous vs
asynchronous prefix copy, execution horizon n at delay 4), tiny (CI).
"""
import argparse
import concurrent.futures as cf
import csv
import glob
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import mujoco_metrics  # noqa: E402

STRATEGIES = ["synchronous", "replace", "blend", "ensemble", "drop_delay", "prefix_copy"]
LABEL = {"synchronous": "synchronous", "replace": "replace", "blend": "blend",
         "ensemble": "ACT temporal ensemble", "drop_delay": "drop-delay",
         "prefix_copy": "DrifOv prefix copy"}
DELAYS = [0, 2, 4, 8]
HORIZONS = [5, 10, 20, 34]  # n + prefix (d + 2) within H = 40 for the asynchronous copy at d = 4
SYNC_N = 20  # the synchronous strategy's execution horizon in the strategy grid
MARK_BEGIN = "<!-- mujoco-eval:begin -->"
MARK_END = "<!-- mujoco-eval:end -->"


def cells(grids, objectives):
    """(cell id, objective, strategy, delay, trigger dict) of the grids asked for."""
    out = []
    main = objectives[0]
    for g in grids:
        if g == "main":
            for s in STRATEGIES:
                for d in DELAYS:
                    out.append((f"{main}/{s}/d{d}", main, s, d, trigger(s, None)))
        elif g == "objectives":
            for o in objectives[1:]:
                for s in ("prefix_copy", "replace"):
                    for d in DELAYS:
                        out.append((f"{o}/{s}/d{d}", o, s, d, trigger(s, None)))
        elif g == "horizon":
            for s in ("synchronous", "prefix_copy"):
                for n in HORIZONS:
                    out.append((f"{main}/{s}/d4/n{n}", main, s, 4, trigger(s, n)))
        elif g == "tiny":
            for s in ("prefix_copy", "synchronous"):
                out.append((f"{main}/{s}/d2", main, s, 2, trigger(s, 10 if s == "synchronous"
                                                                  else None)))
        else:
            raise SystemExit(f"eval_mujoco.py: unknown grid '{g}'")
    return out


def trigger(strategy, n):
    """The trigger of a cell; None: the base config's (how the head is deployed)."""
    if strategy == "synchronous":
        return {"mode": "period", "period_steps": n or SYNC_N}
    if n is not None:
        return {"mode": "period", "period_steps": n}
    return None


def episode_config(base, cell, head_dir, mj_seed, rec_dir, worker_priority=0):
    _, _, strategy, delay, trig = cell
    c = json.loads(json.dumps(base))
    mj = c["hal"]["mujoco"]
    mj["seed"] = mj_seed
    mj.pop("cameras", None)  # nothing to render: the features come from the scene
    b = c["policy"]["builtin"]
    # Absolute: driftd resolves a relative path against the config file's folder, and the
    # episode's file lies next to the base config, not where --heads was given.
    b["model"]["weights"] = os.path.abspath(os.path.join(head_dir, "head.safetensors"))
    b["model"]["stats"] = os.path.abspath(os.path.join(head_dir, "stats.json"))
    b["strategy"] = strategy
    if trig is not None:
        b["trigger"] = dict(trig)
    delay_cfg = dict(b.get("delay", {}))
    delay_cfg["initial_steps"] = delay  # the delay is exact: no cold-start guess needed
    b["delay"] = delay_cfg
    b["inject_latency"] = {"mode": "sim_steps", "steps": delay}
    if worker_priority > 0:
        # Under lock-step the RT loop waits for the worker at each request: a worker that a
        # loaded machine wakes late only costs wall time, never outcome, but that time was most
        # of an episode (measured: 5.7-9.0 s -> 1.4-1.6 s of the run at load ~8).
        b["priority"] = worker_priority
    c["recording"] = {"enabled": True, "dir": rec_dir, "autostart": True, "ring_ticks": 16384, "ring_chunks": 256,
                      "max_file_bytes": 256 << 20, "max_dir_bytes": 1 << 30}
    c.get("telemetry", {}).pop("dds", None)
    return c


def run_episode(job):
    """One driftd process: returns the CSV row of the episode."""
    (cell, e, head_dir, head_seed, mj_seed, base, base_dir, a) = job
    cid, objective, strategy, delay, trig = cell
    tmp = tempfile.mkdtemp(prefix="mjeval-", dir=a.tmp)
    path = None
    try:
        rec = os.path.join(tmp, "rec")
        os.makedirs(rec)
        cfg = episode_config(base, cell, head_dir, mj_seed, rec, a.worker_priority)
        # Relative paths of the base config (the MJCF) stay relative to its folder.
        path = os.path.join(base_dir, f".mjeval-{os.getpid()}-{e}-{abs(hash(cid)) % 10**8}.yaml")
        with open(path, "w") as f:
            yaml.safe_dump(cfg, f, sort_keys=False)
        report = os.path.join(tmp, "report.json")
        t0 = time.monotonic()
        p = subprocess.run([a.driftd, "--config", path, "--sim-speed", "max", "--sim-duration",
                            str(a.sim_duration), "--stop-on-success", str(a.success_hold),
                            "--report-json", report, "--no-status", "--shm-name",
                            f"/mjeval-{os.getpid()}-{e}-{abs(hash(cid)) % 10**6}"],
                           capture_output=True, text=True, timeout=a.timeout)
        wall = time.monotonic() - t0
        row = {"cell": cid, "objective": objective, "strategy": strategy, "delay": delay,
               "n": trig["period_steps"] if trig is not None else "",
               "episode": e, "head_seed": head_seed, "mujoco_seed": mj_seed, "exit": p.returncode,
               "wall_s": round(wall, 3)}
        if not os.path.exists(report):
            row["error"] = p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "no report"
            return row
        r = json.load(open(report))
        d, t = r["driftd"], r["telemetry"]
        mj = d["mujoco"]
        row.update({"success": int(bool(mj["success"])), "first_success_s": mj["first_success_s"],
                    "stop_reason": d["stop_reason"], "sim_time_s": d["sim_time_s"],
                    "underruns": t["underruns"], "faults": t["faults"],
                    "prefix_mismatch": d["worker"]["prefix_mismatch"],
                    "governor_hold": d["worker"]["governor"]["hold"],
                    # A record the recorder dropped voids the episode's metrics (not its outcome).
                    "rec_dropped": d["recording"]["dropped_ticks"] + d["recording"]["dropped_chunks"]})
        files = glob.glob(os.path.join(rec, "*.mcap"))
        if files and row["rec_dropped"] == 0:
            t1 = time.monotonic()
            row.update(mujoco_metrics.episode_metrics(files[0]))
            row["metrics_s"] = round(time.monotonic() - t1, 3)
        return row
    finally:
        # Also after a timeout or a crash: the episode's file lies in the repository's config/.
        if path is not None and os.path.exists(path):
            os.unlink(path)
        shutil.rmtree(tmp, ignore_errors=True)


def find_heads(heads, objective):
    """{training seed: folder} of <heads>/<objective>-s<seed>/ with head.safetensors."""
    out = {}
    for d in sorted(glob.glob(os.path.join(heads, f"{objective}-s*"))):
        s = d.rsplit("-s", 1)[1]
        if s.isdigit() and os.path.exists(os.path.join(d, "head.safetensors")):
            out[int(s)] = d
    return out


def wilson(k, n, z=1.959964):
    if n == 0:
        return (math.nan, math.nan, math.nan)
    p = k / n
    den = 1 + z * z / n
    c = (p + z * z / (2 * n)) / den
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (p, max(0.0, c - h), min(1.0, c + h))


def fnum(x):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return math.nan
    return v


def mean(rows, key):
    v = [fnum(r.get(key)) for r in rows]
    v = [x for x in v if not math.isnan(x)]
    return sum(v) / len(v) if v else math.nan


def summarize(rows):
    """Per cell: episodes, success with its Wilson 95 % interval, per training seed, metrics."""
    by = {}
    for r in rows:
        by.setdefault(r["cell"], []).append(r)
    out = []
    for cid, rs in by.items():
        ok = [r for r in rs if str(r.get("success", "")) in ("1", "0")]
        k = sum(int(r["success"]) for r in ok)
        p, lo, hi = wilson(k, len(ok))
        seeds = {}
        for r in ok:
            seeds.setdefault(str(r["head_seed"]), []).append(int(r["success"]))
        s = {"cell": cid, "objective": rs[0]["objective"], "strategy": rs[0]["strategy"],
             "delay": rs[0]["delay"], "n": rs[0].get("n", ""), "episodes": len(ok),
             "errors": len(rs) - len(ok), "successes": k, "success": p, "ci_lo": lo,
             "ci_hi": hi,
             "per_seed": " ".join(f"s{q}:{sum(v)}/{len(v)}" for q, v in sorted(seeds.items())),
             "first_success_s": mean([r for r in ok if r["success"] in (1, "1")],
                                     "first_success_s")}
        for key in ("seam_dpos_mean", "seam_dvel_mean", "jerk_spike_median", "own_v_over_limit",
                    "own_a_over_limit", "own_jerk_max_arm", "clamps_per_tick",
                    "clamped_tick_frac", "clamp_frac_position", "clamp_frac_velocity",
                    "clamp_frac_acceleration", "clamp_frac_feed_forward", "hold_s", "delay_mean",
                    "underruns", "wall_s", "inside_prefix", "inside_prefix_nonzero"):
            s[key] = mean(ok, key)
        s["inside_prefix_nonzero_total"] = sum(fnum(r.get("inside_prefix_nonzero")) or 0
                                               for r in ok if r.get("inside_prefix_nonzero")
                                               not in (None, ""))
        out.append(s)
    return out


def fmt(x, nd=2):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def describe_trigger(base):
    t = (base or {}).get("policy", {}).get("builtin", {}).get("trigger")
    if not t:
        return "adaptive trigger (d_est + 2 rows before the end)"
    if t.get("mode") == "period":
        return f"period trigger of {t.get('period_steps', 10)} steps (the base config's)"
    return f"adaptive trigger (d_est + {t.get('margin', 2)} rows before the end)"


def markdown(summary, meta, base=None):
    def table(rows, with_n):
        h = ("| head | strategy | d | " + ("n | " if with_n else "") +
             "episodes | success [95 % CI] | per seed | seam dpos / dvel (rad, rad/s) | "
             "jerk spike | own max v / a (x limit) | own max jerk (rad/s³) | clamps/tick | "
             "clamped ticks: pos / vel / acc / ff | hold s | delay |")
        sep = "|" + "---|" * (h.count("|") - 1)
        lines = [h, sep]
        for s in rows:
            lines.append(
                f"| {s['objective']} | {LABEL.get(s['strategy'], s['strategy'])} | {s['delay']} | "
                + (f"{s['n']} | " if with_n else "") +
                f"{s['episodes']} | {fmt(100 * s['success'], 0)} % [{fmt(100 * s['ci_lo'], 0)}, "
                f"{fmt(100 * s['ci_hi'], 0)}] | {s['per_seed']} | "
                f"{fmt(s['seam_dpos_mean'], 3)} / {fmt(s['seam_dvel_mean'], 2)} | "
                f"{fmt(s['jerk_spike_median'], 1)} | {fmt(s['own_v_over_limit'], 2)} / "
                f"{fmt(s['own_a_over_limit'], 2)} | {fmt(s['own_jerk_max_arm'], 0)} | "
                f"{fmt(s['clamps_per_tick'], 2)} | {fmt(100 * s['clamp_frac_position'], 0)} / "
                f"{fmt(100 * s['clamp_frac_velocity'], 0)} / "
                f"{fmt(100 * s['clamp_frac_acceleration'], 0)} / "
                f"{fmt(100 * s['clamp_frac_feed_forward'], 0)} % | {fmt(s['hold_s'], 2)} | "
                f"{fmt(s['delay_mean'], 1)} |")
        return "\n".join(lines)

    order = {s: i for i, s in enumerate(STRATEGIES)}
    key = lambda s: (s["objective"], order.get(s["strategy"], 9), int(s["delay"]),  # noqa: E731
                     int(s["n"]) if str(s["n"]).isdigit() else 0)
    strat = sorted([s for s in summary if "/n" not in s["cell"]], key=key)
    hor = sorted([s for s in summary if "/n" in s["cell"]], key=key)
    out = [MARK_BEGIN, "", meta, ""]
    if strat:
        out += ["**Strategies × injected delay** (exact, in action steps of 20 ms; "
                f"{describe_trigger(base)} for the asynchronous strategies, synchronous "
                f"n = {SYNC_N}):", "",
                table(strat, False), ""]
    if hor:
        out += ["**Execution horizon n** at d = 4 (synchronous: n rows, then hold while "
                "planning; prefix copy: the period trigger of n steps):", "", table(hor, True), ""]
    out += ["Columns: success = the success detector held for the stop time at the end (Wilson "
            "95 % interval); per seed = successes of the heads of training seeds 0, 1, 2; seams "
            "at adoptions (mean); jerk spike = median over seams of the seam jerk / the new "
            "chunk's interior jerk; own v / a = the executed rows *before* the safety filter, "
            "max over the episode of |v| / velocity_limit and |a| / acceleration_limit (mean over "
            "episodes); clamps/tick = joint values the filter changed per tick; clamped ticks = "
            "share of ticks on which each limit clamped (position, velocity rate, acceleration, "
            "feed-forward); hold = seconds with no chunk covering the step; delay = the measured "
            "k_adopt − obs_step.", "", MARK_END]
    return "\n".join(out)


def update_between_markers(path, text):
    body = open(path).read() if os.path.exists(path) else ""
    if MARK_BEGIN in body and MARK_END in body:
        a = body.index(MARK_BEGIN)
        b = body.index(MARK_END) + len(MARK_END)
        body = body[:a] + text + body[b:]
    else:
        body = body.rstrip("\n") + "\n\n" + text + "\n"
    open(path, "w").write(body)


FIELDS = ["cell", "objective", "strategy", "delay", "n", "episode", "head_seed", "mujoco_seed",
          "exit", "error", "success", "first_success_s", "stop_reason", "sim_time_s", "wall_s",
          "metrics_s", "rec_dropped", "underruns", "faults", "prefix_mismatch", "governor_hold", "ticks",
          "adoptions", "delay_mean", "delay_min", "delay_max", "hold_s", "seams",
          "seam_dpos_mean", "seam_dpos_max", "seam_dvel_mean", "seam_dvel_max",
          "jerk_spike_median", "inside_prefix", "inside_prefix_nonzero", "own_v_over_limit",
          "own_a_over_limit", "own_v_max_arm", "own_a_max_arm", "own_jerk_max_arm",
          "clamps_per_tick", "clamped_tick_frac", "clamp_frac_position", "clamp_frac_velocity",
          "clamp_frac_acceleration", "clamp_frac_feed_forward"]


def write_outputs(a, rows, meta, base=None):
    summary = summarize(rows)
    with open(os.path.join(a.out, "cells.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(summary[0].keys()) if summary else ["cell"])
        w.writeheader()
        for s in summary:
            w.writerow(s)
    md = markdown(summary, meta, base)
    open(os.path.join(a.out, "table.md"), "w").write(md + "\n")
    for path in a.benchmarks or []:
        update_between_markers(path, md)
    return summary


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--heads", default="data/mujoco_heads",
                    help="folder of <objective>-s<seed>/ heads")
    ap.add_argument("--objectives", default="idp,mse,self",
                    help="the DrifOv objective first, then the baselines")
    ap.add_argument("--base-config", default=os.path.join(ROOT, "config", "mujoco-pick-head.yaml"))
    ap.add_argument("--driftd", default=os.path.join(ROOT, "build", "daemon", "driftd"))
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "mujoco_eval"))
    ap.add_argument("--grid", default="main,objectives,horizon")
    ap.add_argument("--episodes", type=int, default=51, help="per cell (17 per training seed)")
    ap.add_argument("--seed-base", type=int, default=1000)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--sim-duration", type=float, default=14.0, help="simulated s per episode")
    ap.add_argument("--success-hold", type=float, default=0.5,
                    help="stop once the success detector held this long (simulated s)")
    ap.add_argument("--worker-priority", type=int, default=70,
                    help="SCHED_FIFO priority of the inference worker (below rt.priority; 0: "
                         "normal scheduling); wall time only, the delays are exact either way")
    ap.add_argument("--timeout", type=float, default=300.0, help="wall s per episode")
    ap.add_argument("--deadline", type=float, default=0.0,
                    help="stop starting episodes after this many wall seconds (0: none)")
    ap.add_argument("--tmp", default=None, help="folder for the per-episode recordings")
    ap.add_argument("--benchmarks", action="append", help="file whose marked section to update")
    ap.add_argument("--report-only", action="store_true", help="only the tables from episodes.csv")
    ap.add_argument("--note", default="", help="a line for the table's header (machine, load)")
    a = ap.parse_args(argv)
    os.makedirs(a.out, exist_ok=True)
    ep_csv = os.path.join(a.out, "episodes.csv")
    rows = list(csv.DictReader(open(ep_csv))) if os.path.exists(ep_csv) else []
    objectives = a.objectives.split(",")
    grid = cells(a.grid.split(","), objectives)
    # The command that regenerates the grid (a rerun continues episodes.csv).
    cmdline = (f"/usr/bin/python3 tools/research/eval_mujoco.py --heads {a.heads} --objectives "
               f"{a.objectives} --base-config {os.path.relpath(a.base_config, ROOT)} --out "
               f"{os.path.relpath(a.out, ROOT)} --grid {a.grid} --episodes {a.episodes} "
               f"--seed-base {a.seed_base} --sim-duration {a.sim_duration:g} --success-hold "
               f"{a.success_hold:g} --jobs {a.jobs}")
    cpu = ""
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo")
                   if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    def meta_line():
        return (f"Generated by `{cmdline}` on {platform.node()} ({cpu}, {os.cpu_count()} CPUs, "
                f"load average {os.getloadavg()[0]:.1f} when written; the exact lock-step delays "
                f"make the outcome independent of the load, only the wall time depends on it). "
                f"{a.note}").strip()
    base_path = os.path.abspath(a.base_config)
    base = yaml.safe_load(open(base_path)) if os.path.exists(base_path) else None
    if a.report_only:
        write_outputs(a, rows, meta_line(), base)
        return 0
    heads = {o: find_heads(a.heads, o) for o in set(c[1] for c in grid)}
    for o, h in heads.items():
        if not h:
            raise SystemExit(f"eval_mujoco.py: no {o}-s<seed>/head.safetensors in {a.heads}")
    done = {(r["cell"], int(r["episode"])) for r in rows if r.get("success") in ("0", "1")}
    jobs = []
    for e in range(a.episodes):
        for cell in grid:
            if (cell[0], e) in done:
                continue
            seeds = sorted(heads[cell[1]])
            s = seeds[e % len(seeds)]
            jobs.append((cell, e, heads[cell[1]][s], s, a.seed_base + e, base,
                         os.path.dirname(base_path), a))
    new_file = not os.path.exists(ep_csv)
    f = open(ep_csv, "a", newline="")
    w = csv.DictWriter(f, fieldnames=FIELDS, extrasaction="ignore")
    if new_file:
        w.writeheader()
    t0 = time.monotonic()
    print(f"eval_mujoco.py: {len(jobs)} episodes to run ({len(grid)} cells x {a.episodes}), "
          f"{a.jobs} in parallel", flush=True)
    n_done = 0
    with cf.ProcessPoolExecutor(max_workers=a.jobs) as pool:
        pending = set()
        it = iter(jobs)
        while True:
            while len(pending) < 2 * a.jobs:
                if a.deadline > 0 and time.monotonic() - t0 > a.deadline:
                    break
                j = next(it, None)
                if j is None:
                    break
                pending.add(pool.submit(run_episode, j))
            if not pending:
                break
            fin, pending = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            for fu in fin:
                row = fu.result()
                w.writerow(row)
                f.flush()
                rows.append({k: str(v) for k, v in row.items()})
                n_done += 1
                if n_done % 20 == 0 or n_done == len(jobs):
                    el = time.monotonic() - t0
                    print(f"  {n_done}/{len(jobs)} episodes, {el:.0f} s, "
                          f"{el / n_done:.2f} s per episode", flush=True)
    f.close()
    write_outputs(a, rows, meta_line(), base)
    return 0


if __name__ == "__main__":
    sys.exit(main())
