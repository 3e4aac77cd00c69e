"""driftd's episode stop conditions on the MuJoCo scene, through a real driftd process with the
scripted expert (no cameras): --stop-on-success ends the run once the success detector has held
that long in simulated time (at --sim-speed 2: the expert paces itself on wall time, so at max
speed it would fall behind the simulation), --sim-duration after exactly that much simulated
time (at --sim-speed max).
Run by ctest (mujoco_driftd_stop_conditions) with DRIFTD set."""
import json
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
DRIFTD = os.environ.get("DRIFTD", os.path.join(ROOT, "build", "daemon", "driftd"))


def config(tmp):
    text = open(os.path.join(ROOT, "config", "mujoco-pick.yaml")).read()
    text = text.replace("../models/mujoco/pick_place.xml",
                        os.path.join(ROOT, "models", "mujoco", "pick_place.xml"))
    # No cameras: nothing to render, as in the evaluation.
    text = re.sub(r"\n    cameras:.*?(?=\n\S)", "\n", text, flags=re.S)
    path = os.path.join(tmp, "pick.yaml")
    open(path, "w").write(text)
    return path


def run(tmp, cfg, name, speed, *args):
    report = os.path.join(tmp, name + ".json")
    p = subprocess.run([DRIFTD, "--config", cfg, "--sim-speed", speed, "--report-json", report,
                        "--shm-name", f"/drift-stop-{os.getpid()}-{name}", "--no-status", *args],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    d = json.load(open(report))["driftd"]
    m = re.search(r"safe stop reached \(standstill\) at step \d+ \(tick (\d+)\)", p.stderr)
    d["safe_stop_tick"] = int(m.group(1)) if m else -1
    return d


def main():
    with tempfile.TemporaryDirectory() as tmp:
        cfg = config(tmp)
        d = run(tmp, cfg, "success", "2", "--stop-on-success", "0.5", "--sim-duration", "20")
        m = d["mujoco"]
        assert d["stop_reason"] == "success", d["stop_reason"]
        assert m["success"] and m["succeeded_during_run"], m
        # The expert releases the cube at ~7.5 s (docs/mujoco.md): well before the 20 s bound.
        assert 5.0 < m["first_success_s"] < 15.0, m["first_success_s"]
        assert m["success_held_s"] >= 0.5, m["success_held_s"]
        # The stop began once the detector had held 0.5 s: checked every 2 ms of wall time (4 ms
        # of simulated time at speed 2; a loaded machine may wake the supervisor later).
        assert m["first_success_s"] + 0.5 <= d["sim_time_s"] < m["first_success_s"] + 1.5, d
        assert d["sim_time_s"] < 20.0
        d = run(tmp, cfg, "duration", "max", "--stop-on-success", "0.5", "--sim-duration", "3")
        assert d["stop_reason"] == "sim_duration", d["stop_reason"]
        # The RT loop requests the safe stop at tick 3000 itself; the supervisor notices within
        # its 2 ms of wall time (the report's sim_time_s is then).
        assert 3.0 <= d["sim_time_s"] < 5.0, d["sim_time_s"]
        # ... so the deceleration (decelerate_time_s 0.2 = 200 ticks) starts at exactly 3 s,
        # however late the supervisor wakes.
        assert 3000 < d["safe_stop_tick"] <= 3000 + 200 + 20, d["safe_stop_tick"]
        assert not d["mujoco"]["succeeded_during_run"] and d["mujoco"]["first_success_s"] == -1.0
    print("ok")


if __name__ == "__main__":
    sys.exit(main())
