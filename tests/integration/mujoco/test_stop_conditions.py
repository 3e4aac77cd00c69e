"""driftd's episode stop conditions on the MuJoCo scene, through a real driftd process with the
scripted expert at --sim-speed max (no cameras): --stop-on-success ends the run once the success
detector has held that long in simulated time, --sim-duration after that much simulated time.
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


def run(tmp, cfg, name, *args):
    report = os.path.join(tmp, name + ".json")
    p = subprocess.run([DRIFTD, "--config", cfg, "--sim-speed", "max", "--report-json", report,
                        "--shm-name", f"/drift-stop-{os.getpid()}-{name}", "--no-status", *args],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-3000:]
    return json.load(open(report))["driftd"]


def main():
    with tempfile.TemporaryDirectory() as tmp:
        cfg = config(tmp)
        d = run(tmp, cfg, "success", "--stop-on-success", "0.5", "--sim-duration", "20")
        m = d["mujoco"]
        assert d["stop_reason"] == "success", d["stop_reason"]
        assert m["success"] and m["succeeded_during_run"], m
        # The expert releases the cube at ~7.5 s (docs/mujoco.md): well before the 20 s bound.
        assert 5.0 < m["first_success_s"] < 15.0, m["first_success_s"]
        assert m["success_held_s"] >= 0.5, m["success_held_s"]
        # The stop began once the detector had held 0.5 s: checked every 2 ms of wall time, so
        # at max speed at most a few hundred simulated ms after that.
        assert m["first_success_s"] + 0.5 <= d["sim_time_s"] < m["first_success_s"] + 3.0, d
        assert d["sim_time_s"] < 20.0
        d = run(tmp, cfg, "duration", "--stop-on-success", "0.5", "--sim-duration", "3")
        assert d["stop_reason"] == "sim_duration", d["stop_reason"]
        assert 3.0 <= d["sim_time_s"] < 5.0, d["sim_time_s"]
        assert not d["mujoco"]["succeeded_during_run"] and d["mujoco"]["first_success_s"] == -1.0
        assert d["telemetry"]["overruns"] == 0 if "telemetry" in d else True
    print("ok")


if __name__ == "__main__":
    sys.exit(main())
