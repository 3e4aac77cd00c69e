"""MuJoCo demonstrations end to end, with real driftd processes: tools/research/record_demos.py
records two seeds with the scripted expert; the recordings' /drift/truth channel holds one sample
per action step, taken at the step's first tick (its joints equal the state that tick read, bit
for bit); the HDF5 file's obs/cube_pose, rewards, success and seed match the recordings and
the manifest; obs/mujoco_tokens equal the Python mirror's tokens of obs/cube_pose.

    test_record_demos.py DRIFTD SOURCE_DIR
"""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

import h5py
import numpy as np

DRIFTD, SRC = sys.argv[1:3]
sys.path.insert(0, os.path.join(SRC, "tools", "record"))
sys.path.insert(0, os.path.join(SRC, "tools", "reference", "train"))
from mcap_read import Recording  # noqa: E402
from mujoco_features import tokens_from_cube_pose  # noqa: E402

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def main():
    out = tempfile.mkdtemp(prefix="drift-demos-test-")
    p = subprocess.run(["/usr/bin/python3", os.path.join(SRC, "tools", "research", "record_demos.py"),
                        "2", out, "--first-seed", "5", "--sim-speed", "4", "--keep", "2",
                        "--tokens", "16", "--driftd", DRIFTD],
                       capture_output=True, text=True, timeout=150)
    print(p.stdout + p.stderr)
    check(p.returncode == 0, "record_demos.py records two seeds")
    with open(os.path.join(out, "manifest.csv")) as f:
        rows = list(csv.DictReader(f))
    check([r["seed"] for r in rows] == ["5", "6"], "the manifest lists both seeds")
    check(all(r["success"] == "True" for r in rows), "the expert placed the cube on both seeds")
    check(all(int(r["underruns"]) == 0 for r in rows), "no underrun")
    hdf5 = os.path.join(out, "demos.hdf5")
    with h5py.File(hdf5, "r") as f:
        data = f["data"]
        # A loaded machine may make the loop miss a whole step: such an episode is listed as
        # incomplete (with the gap) and left out of the file.
        demos = [r["demo"] for r in rows if r["demo"]]
        check(sorted(data.keys()) == sorted(demos) and len(set(demos)) == len(demos),
              f"one demo per complete seed ({demos})")
        check(all((r["complete"] == "True") == bool(r["demo"]) for r in rows)
              and all(r["complete"] == "True" or int(r["max_step_gap"] or 0) > 1
                      or int(r["dropped"]) > 0 for r in rows),
              "an incomplete seed says why (a step gap or dropped records)")
        total = 0
        for row in rows:
            rec = Recording(row["mcap"])
            truth = rec.topic("/drift/truth")
            first = {}
            for t in rec.topic("/drift/tick"):
                first.setdefault(t["k"], t)
            steps = sorted(first)
            check([m["k"] for m in truth] == steps,
                  f"seed {row['seed']}: one /drift/truth sample per recorded step")
            check(all(m["tick"] == first[m["k"]]["tick"] for m in truth),
                  f"seed {row['seed']}: each sample at its step's first tick")
            check(all(m["q"] == first[m["k"]]["state"]["position"] for m in truth),
                  f"seed {row['seed']}: the sample's joints are the state that tick read, "
                  "bit for bit")
            node_dir = os.path.join(SRC, "tests", "integration", "record", "node")
            if shutil.which("node") and os.path.isdir(os.path.join(node_dir, "node_modules",
                                                                   "@mcap", "core")):
                q = subprocess.run(["node", os.path.join(node_dir, "mcap_check.mjs"), row["mcap"]],
                                   capture_output=True, text=True, cwd=node_dir)
                res = json.loads(q.stdout.strip().splitlines()[-1] or "{}")
                check(q.returncode == 0 and res.get("ok")
                      and res["topics"].get("/drift/truth") == len(truth),
                      f"seed {row['seed']}: @mcap/core reads every /drift/truth message")
            else:
                print("note: @mcap/core not installed (scripts/install-deps.sh): not cross-read")
            check(truth[0]["sim_ticks"] == 0 and abs(truth[0]["cube_pos"][2] - 0.42) < 1e-3,
                  f"seed {row['seed']}: the first sample is the cube resting at activation")
            if not row["demo"]:
                print(f"note: seed {row['seed']} incomplete on this machine: no HDF5 checks")
                continue
            g = data[row["demo"]]
            T = int(g.attrs["num_samples"])
            total += T
            pose = g["obs/cube_pose"][()]
            want = np.array([m["cube_pos"] + m["cube_quat"] for m in truth])
            check(pose.shape == (T, 7) and np.array_equal(pose, want),
                  f"seed {row['seed']}: obs/cube_pose is the recorded truth, exactly")
            check(g["obs/joint_pos"].shape == (T, 7) and g["actions"].shape == (T, 7),
                  f"seed {row['seed']}: joint_pos and actions [T, 7]")
            check(np.array_equal(g["rewards"][()], np.array([float(m["success"]) for m in truth])),
                  f"seed {row['seed']}: rewards are the success detector per step")
            check(bool(g.attrs["success"]) and g.attrs["seed"] == int(row["seed"]),
                  f"seed {row['seed']}: attrs success and seed")
            # The cube ends placed: inside the target region (centre 0.45, -0.2; half 5 cm).
            check(abs(pose[-1, 0] - 0.45) < 0.05 and abs(pose[-1, 1] + 0.2) < 0.05,
                  f"seed {row['seed']}: the last cube pose is in the target")
            tok = g["obs/mujoco_tokens"][()]
            check(tok.shape == (T, 6, 16) and np.array_equal(tok, tokens_from_cube_pose(pose, 16)),
                  f"seed {row['seed']}: obs/mujoco_tokens are the mirror's tokens")
        check(int(data.attrs["total"]) == total, "data attrs total")
        check('"hal": "mujoco"' in data.attrs["env_args"], "env_args names the HAL")
    if failures:
        print(f"{len(failures)} check(s) failed")
        return 1
    subprocess.run(["rm", "-rf", out])
    return 0


if __name__ == "__main__":
    sys.exit(main())
