#!/usr/bin/python3
"""Records MuJoCo pick-and-place demonstrations through driftd: one driftd run per seed with
the scripted expert (config/mujoco-pick.yaml, policy.source mujoco_expert), the recorder
autostarted into a temporary directory, then every successful episode converted into one
robomimic HDF5 file (tools/record/mcap_to_hdf5.py) with a manifest. docs/mujoco_features.md
("Demonstrations") gives the command, the cost and why these settings.

    /usr/bin/python3 tools/research/record_demos.py N OUT_DIR [--first-seed 1] [--sim-speed 6]

Per seed the config is config/mujoco-pick.yaml with hal.mujoco.seed = seed, no cameras (the
policy observation is low-dimensional state: rendering two 224x224 cameras would cost most of
the CPU and record nothing the dataset uses) and recording.autostart; driftd runs
`--sim-speed S --duration EPISODE_S / S` (EPISODE_S simulated seconds, default 10: the expert
places the cube by about 7.5 s and releases it). Writes OUT_DIR/demos.hdf5,
OUT_DIR/manifest.csv (seed, success, overruns, underruns, ...), keeps the first --keep MCAP
files in OUT_DIR/mcap/ and deletes the others. Exit 0 if every run completed (failures of the
expert are data, listed in the manifest), 1 otherwise."""
import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import h5py
import numpy as np
import yaml

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "tools", "record"))
from mcap_to_hdf5 import convert  # noqa: E402

FIELDS = ["seed", "success", "complete", "first_success_s", "sim_time_s", "overruns",
          "max_consecutive_overruns", "underruns", "faults", "dropped", "max_step_gap", "wall_s",
          "demo", "mcap"]
# Tick records the recorder may buffer: the whole episode at 1 kHz (~4.3 KB each), so a writer
# thread starved by a loaded machine delays the file instead of dropping records.
RING_TICKS = 16384


def seed_config(base_path, seed, rec_dir):
    """The per-seed config: the base with its paths made absolute, the seed, no cameras,
    recording into rec_dir from activation."""
    with open(base_path) as f:
        cfg = yaml.safe_load(f)
    base_dir = os.path.dirname(os.path.abspath(base_path))
    mj = cfg["hal"]["mujoco"]
    mj["model"] = os.path.normpath(os.path.join(base_dir, mj["model"]))
    mj["seed"] = int(seed)
    mj.pop("cameras", None)
    cfg["recording"] = {"enabled": True, "dir": rec_dir, "autostart": True,
                        "ring_ticks": RING_TICKS}
    return cfg


def keep_complete(path, rows):
    """Rewrites the converted file without the demos that have a step gap (the loop missed a
    whole step or more: the executor's step jumped while the lock-step physics did not) or a
    step without a truth sample; marks their rows incomplete and renumbers the others."""
    tmp = path + ".complete"
    total = 0
    with h5py.File(path, "r") as fi, h5py.File(tmp, "w") as fo:
        out = fo.create_group("data")
        n = 0
        for r in rows:
            if not r["demo"]:
                continue
            g = fi["data"][r["demo"]]
            st = g["step"][()]
            r["max_step_gap"] = int(np.diff(st).max()) if len(st) > 1 else 0
            pose = g["obs"].get("cube_pose")
            if (len(st) == 0 or st[0] != 0 or r["max_step_gap"] != 1
                    or pose is None or np.isnan(pose[()]).any()):
                r["complete"] = False
                r["demo"] = ""
                continue
            fi.copy(g, out, f"demo_{n}")
            r["demo"] = f"demo_{n}"
            n += 1
            total += int(g.attrs["num_samples"])
        for k, v in fi["data"].attrs.items():
            out.attrs[k] = v
        out.attrs["total"] = total
    os.replace(tmp, path)
    return total


def run_seed(a, seed, work):
    rec_dir = os.path.join(work, f"rec-{seed}")
    os.makedirs(rec_dir)
    cfg_path = os.path.join(work, f"seed-{seed}.yaml")
    with open(cfg_path, "w") as f:
        yaml.safe_dump(seed_config(a.config, seed, rec_dir), f, sort_keys=False)
    report = os.path.join(work, f"report-{seed}.json")
    cmd = [a.driftd, "--config", cfg_path, "--duration", f"{a.episode_s / a.sim_speed:.6f}",
           "--sim-speed", str(a.sim_speed), "--report-json", report,
           "--shm-name", f"/drift-demos-{os.getpid()}", "--no-status"]
    t0 = time.monotonic()
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                       timeout=60 + 4 * a.episode_s / a.sim_speed)
    wall = time.monotonic() - t0
    if p.returncode != 0 or not os.path.exists(report):
        sys.stderr.write(f"seed {seed}: driftd exit {p.returncode}\n{p.stdout[-2000:]}\n")
        return None
    with open(report) as f:
        r = json.load(f)
    m = r["driftd"]["mujoco"]
    t = r["telemetry"]
    mcaps = sorted(os.path.join(rec_dir, n) for n in os.listdir(rec_dir) if n.endswith(".mcap"))
    if len(mcaps) != 1:
        sys.stderr.write(f"seed {seed}: {len(mcaps)} recordings in {rec_dir}\n")
        return None
    rc = r["driftd"].get("recording") or {}
    dropped = int(rc.get("dropped_ticks", 0)) + int(rc.get("dropped_chunks", 0))
    return {"seed": seed, "success": bool(m["success"]), "complete": dropped == 0,
            "dropped": dropped, "max_step_gap": "",
            "first_success_s": m.get("first_success_s", -1), "sim_time_s": m["sim_time_s"],
            "overruns": t["overruns"], "max_consecutive_overruns": t["max_consecutive_overruns"],
            "underruns": t["underruns"], "faults": t["faults"], "wall_s": round(wall, 3),
            "demo": "", "mcap": mcaps[0]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("n", type=int, help="seeds to run")
    ap.add_argument("out_dir")
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--sim-speed", type=float, default=6.0)
    ap.add_argument("--episode-s", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--config", default=os.path.join(ROOT, "config", "mujoco-pick.yaml"))
    ap.add_argument("--driftd", default=os.path.join(ROOT, "build", "daemon", "driftd"))
    ap.add_argument("--keep", type=int, default=3, help="MCAP files kept in OUT_DIR/mcap")
    ap.add_argument("--include-failures", action="store_true",
                    help="convert the expert's failed episodes too (attrs success false)")
    ap.add_argument("--tokens", type=int, default=0, metavar="VL_DIM",
                    help="also write obs/mujoco_tokens of this width")
    a = ap.parse_args()
    os.makedirs(a.out_dir, exist_ok=True)
    work = tempfile.mkdtemp(prefix="drift-demos-")
    rows, broken = [], 0
    t0 = time.monotonic()
    try:
        for seed in range(a.first_seed, a.first_seed + a.n):
            row = run_seed(a, seed, work)
            if row is None:
                broken += 1
                continue
            rows.append(row)
            print(f"seed {seed}: success {row['success']}, overruns {row['overruns']}, "
                  f"underruns {row['underruns']}, {row['wall_s']} s", flush=True)
        # An episode with dropped records has steps without a tick or a truth sample: not a
        # demonstration to learn from (listed in the manifest, complete = False).
        use = [r for r in rows if r["complete"] and (r["success"] or a.include_failures)]
        for i, r in enumerate(use):
            r["demo"] = f"demo_{i}"
        hdf5 = os.path.join(a.out_dir, "demos.hdf5")
        tmp = hdf5 + ".part"
        total = 0
        if use:
            convert(tmp, [r["mcap"] for r in use], a.tokens)
            total = keep_complete(tmp, use)
            os.replace(tmp, hdf5)
            use = [r for r in use if r["demo"]]
        keep_dir = os.path.join(a.out_dir, "mcap")
        os.makedirs(keep_dir, exist_ok=True)
        for i, r in enumerate(rows):
            if i < a.keep:
                dst = os.path.join(keep_dir, f"seed-{r['seed']}.mcap")
                shutil.move(r["mcap"], dst)
                r["mcap"] = dst
            else:
                r["mcap"] = ""
        with open(os.path.join(a.out_dir, "manifest.csv"), "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=FIELDS)
            w.writeheader()
            w.writerows(rows)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    ok = sum(r["success"] for r in rows)
    incomplete = sum(not r["complete"] for r in rows)
    wall = time.monotonic() - t0
    print(f"{a.out_dir}: {len(use)} demos ({total} samples) in demos.hdf5; expert success "
          f"{ok}/{len(rows)}; {incomplete} incomplete (dropped records, missed steps); "
          f"{broken} runs broken; {wall:.0f} s "
          f"({wall / max(1, a.n):.2f} s per seed)")
    return 0 if broken == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
