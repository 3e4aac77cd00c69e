"""Recording end to end, with real processes: driftd (the builtin DrifOv head on the simulated
robot) records an episode from activation; `driftctl record stop|start` ends it and starts a
second one; @mcap/core (an independent reader, in Node) reads every record of both files and
checks the CRCs and counts; `driftd --replay` reproduces the first episode's commands bit for
bit and answers for another interpolation; a damaged file is refused by both readers; the HDF5
converter's demos match the recorded commands.

    test_recording.py DRIFTD DRIFTCTL SOURCE_DIR
Exit 77 (skipped) when node is not installed.
"""
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

DRIFTD, DRIFTCTL, SRC = sys.argv[1:4]
NODE_DIR = os.path.join(SRC, "tests", "integration", "record", "node")
failures = []
SHM = f"/drift-record-test-{os.getpid()}"


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def node_check(path):
    p = subprocess.run(["node", os.path.join(NODE_DIR, "mcap_check.mjs"), path],
                       capture_output=True, text=True, cwd=NODE_DIR)
    try:
        return p.returncode, json.loads(p.stdout.strip().splitlines()[-1])
    except (ValueError, IndexError):
        return p.returncode, {"ok": False, "error": p.stdout + p.stderr}


def ctl(shm, *args):
    p = subprocess.run([DRIFTCTL, "--shm-name", shm, "record", *args, "--timeout", "20"],
                       capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def recorded_ticks():
    """Ticks the recorder has written so far, all episodes."""
    rc, out = ctl(SHM, "status", "--json")
    return json.loads(out)["ticks"] if rc == 0 else 0


def replay(path, *extra):
    p = subprocess.run([DRIFTD, "--replay", path, *extra], capture_output=True, text=True)
    try:
        return p.returncode, json.loads(p.stdout)
    except ValueError:
        return p.returncode, {"error": p.stdout + p.stderr}


def main():
    if shutil.which("node") is None:
        print("SKIP: node is not installed (scripts/install-deps.sh installs nodejs and "
              "@mcap/core); the MCAP files are not checked by an independent reader")
        return 77
    if not os.path.isdir(os.path.join(NODE_DIR, "node_modules", "@mcap", "core")):
        print(f"FAIL: @mcap/core is not installed in {NODE_DIR}: run scripts/install-deps.sh")
        return 1
    tmp = tempfile.mkdtemp(prefix="drift-record-test-")
    shm = SHM
    with open(os.path.join(SRC, "config", "sim.yaml")) as f:
        text = f.read().replace("../models/", os.path.join(SRC, "models") + "/")
    rec_dir = os.path.join(tmp, "rec")
    # ring_ticks: 4 s of ticks, so a machine loaded by parallel builds drops nothing.
    text += f"\nrecording:\n  enabled: true\n  dir: {rec_dir}\n  autostart: true\n  ring_ticks: 4096\n"
    cfg = os.path.join(tmp, "sim.yaml")
    with open(cfg, "w") as f:
        f.write(text)
    report = os.path.join(tmp, "report.json")
    log = open(os.path.join(tmp, "driftd.log"), "w")
    # No --duration: the steps below take what the machine gives them; SIGTERM ends the run.
    proc = subprocess.Popen([DRIFTD, "--config", cfg, "--shm-name", shm,
                             "--no-status", "--report-json", report],
                            stdout=log, stderr=subprocess.STDOUT)
    try:
        def wait_ticks(n):
            """Until the recorder has written n ticks in all (not a wall-clock wait)."""
            for _ in range(3000):
                rc, out = ctl(shm, "status", "--json")
                if rc == 0 and json.loads(out)["ticks"] >= n:
                    return True
                time.sleep(0.02)
            return False

        check(wait_ticks(1000), "driftd records episode 1")
        rc, out = ctl(shm, "stop")
        check(rc == 0 and "episode 1 finished" in out, f"record stop ends episode 1 ({out.strip()})")
        rc, out = ctl(shm, "stop")
        check(rc == 5, "a second stop is refused (no episode)")
        rc, out = ctl(shm, "start")
        check(rc == 0 and "recording episode 2" in out, f"record start opens episode 2 ({out.strip()})")
        rc, out = ctl(shm, "start")
        check(rc == 5 and "already" in out, "a start while recording is refused")
        check(wait_ticks(recorded_ticks() + 1000), "driftd records episode 2")
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        log.close()
    check(proc.returncode == 0, f"driftd exits 0 (got {proc.returncode})")
    with open(report) as f:
        rec = json.load(f)["driftd"]["recording"]
    files = sorted(os.listdir(rec_dir), key=lambda n: int(n.rsplit("-", 1)[1].split(".")[0]))
    check(len(files) == 2, f"two episode files ({files})")
    check(rec["episodes_started"] == 2 and rec["episodes_finished"] == 2 and rec["refused"] == 1,
          f"report: 2 started, 2 finished, 1 refused ({rec})")
    check(rec["dropped_ticks"] == 0 and rec["dropped_chunks"] == 0, "report: nothing dropped")
    paths = [os.path.join(rec_dir, n) for n in files]

    # The independent reader: every record, CRCs, indexes, statistics.
    ticks = messages = 0
    for p in paths:
        rc, r = node_check(p)
        check(rc == 0 and r.get("ok"), f"@mcap/core reads {os.path.basename(p)} ({r.get('error', '')})")
        if not r.get("ok"):
            continue
        t = r["topics"]
        ticks += t.get("/drift/tick", 0)
        messages += r["messages"]
        check(r["compression"] == ["zstd"] and r["chunks"] == r["chunk_indexes"] > 0,
              "zstd chunks, one chunk index each")
        check(t.get("/drift/activation") == 1 and t.get("/drift/chunk", 0) > 0
              # Every chunk gets its verdict in the file, but for the one held when the episode
              # started (judged before it) and one still pending when it ended.
              and t.get("/drift/chunk_event", 0) >= t.get("/drift/chunk", 0) - 2,
              f"activation, chunks and their events recorded ({t})")
        check(r["attachments"] == 1 and r["config_bytes"] == len(text), "the config is attached")
    check(ticks == rec["ticks"] and messages == rec["messages"],
          f"the files hold the reported ticks/messages ({ticks}/{rec['ticks']}, "
          f"{messages}/{rec['messages']})")

    # Replay: bit-identical under the recorded config, a difference under another.
    csv = os.path.join(tmp, "replay.csv")
    rc, r = replay(paths[0], "--replay-out", csv)
    check(rc == 0 and r.get("bit_identical") and r["from_activation"]
          and r["chunks_not_replayable"] == 0,
          f"episode 1 replays bit-identical ({ {k: r.get(k) for k in ('ticks', 'differing_ticks', 'first_difference_tick', 'error')} })")
    check(r.get("replayed", {}).get("adopted") == r.get("recorded", {}).get("adopted", -1) > 0,
          "the replay adopts the recorded chunks")
    cubic = os.path.join(tmp, "cubic.yaml")
    with open(cubic, "w") as f:
        f.write(text.replace("interpolation: linear", "interpolation: cubic"))
    rc, d = replay(paths[0], "--config", cubic)
    check(rc == 0 and d.get("differing_ticks", 0) > 0 and max(d["max_abs_position_diff"]) > 0,
          "another interpolation: the replay reports how the commands differ")
    rc, r2 = replay(paths[1])
    check(rc in (0, 4) and r2.get("from_activation") is False,
          "episode 2 (started mid-run) is reported as not from activation")

    # Damage: one flipped byte in a chunk fails both readers.
    bad = os.path.join(tmp, "bad.mcap")
    b = bytearray(open(paths[0], "rb").read())
    b[len(b) // 3] ^= 0x40
    open(bad, "wb").write(b)
    rc, r = node_check(bad)
    check(rc != 0 and not r.get("ok"), f"@mcap/core refuses a damaged file ({r.get('error', '')[:80]})")
    rc, r = replay(bad)
    check(rc == 1, "driftd --replay refuses a damaged file")

    # HDF5: the converter's demos against the recorded commands (as the replay wrote them).
    h5 = os.path.join(tmp, "demos.hdf5")
    p = subprocess.run(["/usr/bin/python3", os.path.join(SRC, "tools", "record", "mcap_to_hdf5.py"),
                        h5, *paths], capture_output=True, text=True)
    check(p.returncode == 0, f"mcap_to_hdf5 converts both episodes ({p.stderr.strip()[-200:]})")
    import h5py
    import numpy as np
    rows = [line.split(",") for line in open(csv).read().splitlines()]
    head, rows = rows[0], rows[1:]
    J = sum(1 for h in head if h.startswith("recorded_"))
    recorded = {int(r[0]): [float(v) for v in r[2 + J:2 + 2 * J]] for r in rows}
    r_per_step = 20  # config/sim.yaml rates.ticks_per_step
    with h5py.File(h5, "r") as f:
        d0 = f["data"]["demo_0"]
        T = d0.attrs["num_samples"]
        check(set(f["data"].keys()) == {"demo_0", "demo_1"}, "two demos")
        check(f["data"].attrs["total"] == T + f["data"]["demo_1"].attrs["num_samples"],
              "data.attrs.total sums num_samples")
        check(d0["actions"].shape == (T, J) and d0["obs"]["joint_pos"].shape == (T, J),
              f"demo_0 actions and obs are [T, J] ({d0['actions'].shape})")
        ticks0 = d0["tick"][()]
        want = np.array([recorded[int(t)] for t in ticks0])
        check(np.array_equal(d0["actions"][()], want),
              "demo_0 actions equal the recorded commands bit for bit")
        # Missed periods skip ticks, so a step's first recorded tick need not be k * r.
        steps = d0["step"][()]
        check(np.array_equal(ticks0 // r_per_step, steps) and np.all(np.diff(steps) > 0),
              "one sample per action step, at the step's first recorded tick")
        check(d0["dones"][-1] == 1 and d0["dones"][()].sum() == 1, "dones marks the last sample")
        # hal.type sim: no MuJoCo ground truth (tests/integration/mujoco checks it).
        check("cube_pose" not in d0["obs"] and "success" not in d0.attrs
              and not d0["rewards"][()].any(), "no obs/cube_pose, success or rewards without MuJoCo")
    sys.path.insert(0, os.path.join(SRC, "tools", "record"))
    from mcap_to_hdf5 import load_episodes
    ep = load_episodes(h5, horizon=40)
    Tm = min(T, int(h5py.File(h5, "r")["data"]["demo_1"].attrs["num_samples"]))
    check(ep["state"].shape == (2, Tm, J) and ep["chunk"].shape == (2, Tm, 40, J)
          and ep["goal"].shape == (2, Tm), "the trainer's episode arrays")
    check(np.allclose(ep["chunk"][0, 0, :, :], want[:40].astype(np.float32)),
          "a training chunk is the next H recorded actions")

    if failures:
        print(f"{len(failures)} check(s) failed; files kept in {tmp}")
        return 1
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
