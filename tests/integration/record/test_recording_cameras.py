"""Camera frames, chunk provenance and a mid-run episode, with real processes: driftd (the DrifOv
head with camera features, config/sim-camera.yaml) and drift-vision (a synthetic camera and the
built-in encoder) run; `driftctl record start` opens an episode mid-run; once it holds enough
frames and chunk provenance, `driftctl record stop` ends it. @mcap/core (in Node) reads the
frames back; their JPEGs decode (Pillow) to the board's size; frame seqs and capture stamps
rise strictly; each chunk's provenance names frames recorded in the file with their stamps;
`driftd --replay` restores the executor's snapshot and reproduces every command bit for bit.

    test_recording_cameras.py DRIFTD DRIFTCTL DRIFT_VISION SOURCE_DIR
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

DRIFTD, DRIFTCTL, VISION, SRC = (os.path.abspath(a) for a in sys.argv[1:5])
NODE_DIR = os.path.join(SRC, "tests", "integration", "record", "node")
failures = []
SHM = f"/drift-reccam-test-{os.getpid()}"
FRAMES = 12  # frames the episode must hold (30 fps camera: under a second of frames)
PROVENANCE = 4  # chunks with their provenance (the head plans every 5 steps)


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def ctl(*args):
    p = subprocess.run([DRIFTCTL, "--shm-name", SHM, "record", *args, "--timeout", "20"],
                       capture_output=True, text=True)
    return p.returncode, p.stdout + p.stderr


def status():
    rc, out = ctl("status", "--json")
    return json.loads(out) if rc == 0 else {}


def wait_for(pred, what, proc, tries=6000):
    """Polls the recorder's status until pred holds (progress-bounded, not a timed check)."""
    for _ in range(tries):
        if proc.poll() is not None:
            print(f"driftd exited ({proc.returncode}) while waiting for {what}")
            return False
        s = status()
        if s and pred(s):
            return True
        time.sleep(0.02)
    print(f"gave up waiting for {what}: {status()}")
    return False


def adopted():
    """Chunks the executor has adopted so far (driftctl stats), -1 while driftd is not up."""
    p = subprocess.run([DRIFTCTL, "--shm-name", SHM, "stats", "--json"], capture_output=True,
                       text=True)
    try:
        return json.loads(p.stdout)["telemetry"]["chunks_adopted"] if p.returncode == 0 else -1
    except (ValueError, KeyError):
        return -1


def main():
    if shutil.which("node") is None:
        print("SKIP: node is not installed (scripts/install-deps.sh installs it and @mcap/core)")
        return 77
    if not os.path.isdir(os.path.join(NODE_DIR, "node_modules", "@mcap", "core")):
        print(f"FAIL: @mcap/core is not installed in {NODE_DIR}: run scripts/install-deps.sh")
        return 1
    from PIL import Image

    tmp = tempfile.mkdtemp(prefix="drift-reccam-test-")
    with open(os.path.join(SRC, "config", "sim-camera.yaml")) as f:
        text = f.read().replace("../models/", os.path.join(SRC, "models") + "/")
    text = text.replace("shm_name: /driftd-sim-camera", f"shm_name: {SHM}")
    rec_dir = os.path.join(tmp, "rec")
    text += (f"\nrecording:\n  enabled: true\n  dir: {rec_dir}\n  ring_ticks: 4096\n"
             "  cameras: {enabled: true, jpeg_quality: 80}\n")
    cfg = os.path.join(tmp, "sim-camera.yaml")
    with open(cfg, "w") as f:
        f.write(text)
    report = os.path.join(tmp, "report.json")
    dlog = open(os.path.join(tmp, "driftd.log"), "w")
    vlog = open(os.path.join(tmp, "vision.log"), "w")
    driftd = subprocess.Popen([DRIFTD, "--config", cfg, "--no-status", "--report-json", report],
                              stdout=dlog, stderr=subprocess.STDOUT)
    vision = None
    path = None
    try:
        # driftd creates the boards; drift-vision waits for them.
        check(wait_for(lambda s: s.get("episode") == 0, "driftd's recorder", driftd), "driftd is up")
        vision = subprocess.Popen([VISION, "--config", cfg], stdout=vlog, stderr=subprocess.STDOUT)
        # Mid-run: the executor holds a chunk of the head when the episode starts.
        for _ in range(6000):
            if adopted() >= 2 or driftd.poll() is not None:
                break
            time.sleep(0.02)
        check(adopted() >= 2, "driftd executes chunks before the episode starts")
        rc, out = ctl("start")
        check(rc == 0 and "recording episode 1" in out, f"record start mid-run ({out.strip()})")
        # Also long enough for the replay check below (> 1000 ticks): on a quiet machine the
        # frames and provenance arrive within ~550 ticks.
        check(wait_for(lambda s: s["frames"] >= FRAMES and s["provenance"] >= PROVENANCE
                       and s["ticks"] >= 1500,
                       f"{FRAMES} frames, {PROVENANCE} provenance records, 1500 ticks", driftd),
              "the episode records frames and provenance")
        rc, out = ctl("stop")
        check(rc == 0 and "episode 1 finished" in out, f"record stop ({out.strip()})")
        path = status().get("path")
        vision.send_signal(signal.SIGTERM)
        vision.wait(timeout=60)
        driftd.send_signal(signal.SIGTERM)
        driftd.wait(timeout=60)
    finally:
        for p in (vision, driftd):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait()
        dlog.close()
        vlog.close()
    check(driftd.returncode == 0, f"driftd exits 0 (got {driftd.returncode})")
    with open(report) as f:
        rec = json.load(f)["driftd"]["recording"]
    check(rec["frames"] >= FRAMES and rec["frame_bytes"] > 0 and rec["snapshots"] == 1
          and rec["dropped_snapshots"] == 0 and rec["dropped_ticks"] == 0,
          f"report: frames, JPEG bytes, one executor snapshot, nothing dropped ({rec})")

    p = subprocess.run(["node", os.path.join(NODE_DIR, "mcap_check.mjs"), path],
                       capture_output=True, text=True, cwd=NODE_DIR)
    check(p.returncode == 0 and json.loads(p.stdout.strip().splitlines()[-1]).get("ok"),
          f"@mcap/core validates every record and CRC of the file ({p.stdout.strip()[-200:]})")
    frames_dir = os.path.join(tmp, "frames")
    os.makedirs(frames_dir)
    p = subprocess.run(["node", os.path.join(NODE_DIR, "mcap_frames.mjs"), path, frames_dir],
                       capture_output=True, text=True, cwd=NODE_DIR)
    check(p.returncode == 0, f"@mcap/core reads the episode ({p.stderr.strip()[-300:]})")
    got = json.loads(p.stdout.strip().splitlines()[-1]) if p.returncode == 0 else {}
    cams = got.get("cameras", {})
    front = cams.get("/drift/camera/front", [])
    check(list(cams) == ["/drift/camera/front"] and len(front) == rec["frames"],
          f"one channel per camera, every frame written ({ {k: len(v) for k, v in cams.items()} })")
    check(got.get("schemas", {}).get("/drift/camera/front") == "foxglove.CompressedImage",
          "the channel's schema is foxglove.CompressedImage")
    # The board's image size is the cameras' preprocess size (config/sim-camera.yaml: 224 x 224).
    sizes = set()
    for fr in front:
        with Image.open(fr["file"]) as im:
            im.load()
            sizes.add((im.format, im.size, im.mode))
    check(sizes == {("JPEG", (224, 224), "RGB")},
          f"every frame decodes as a 224 x 224 RGB JPEG ({sizes})")
    check(all(fr["width"] == 224 and fr["height"] == 224 and fr["format"] == "jpeg"
              and fr["timestamp"]["sec"] * 10**9 + fr["timestamp"]["nsec"] == fr["capture_ns"]
              and int(fr["log_time"]) == fr["capture_ns"] for fr in front),
          "width/height/format fields; timestamp and log time are the capture stamp")
    seqs = [fr["frame_seq"] for fr in front]
    stamps = [fr["capture_ns"] for fr in front]
    check(all(b > a for a, b in zip(seqs, seqs[1:])) and
          all(b > a for a, b in zip(stamps, stamps[1:])),
          "frame seqs and capture stamps rise strictly")
    check(len(seqs) - 1 + rec["dropped_frames"] + rec["skipped_frames"] >= seqs[-1] - seqs[0],
          "every frame between the first and the last is written or counted")

    prov = got.get("provenance", [])
    chunk_seqs = {c["seq"]: c for c in got.get("chunks", [])}
    by_seq = {fr["frame_seq"]: fr for fr in front}
    joined = [q for q in prov if q["seq"] in chunk_seqs]
    check(len(prov) >= PROVENANCE and len(joined) >= PROVENANCE - 1,
          f"provenance joins the chunk records by seq ({len(joined)} of {len(prov)})")
    check(all(chunk_seqs[q["seq"]]["obs_step"] == q["obs_step"] for q in joined),
          "a chunk's provenance has the chunk's obs_step")
    check(all(q["feature_seq"] > 0 and q["obs_frame_seq0"] > 0
              and q["request_ns"] <= q["publish_ns"] for q in prov),
          "provenance: feature seq, frame seq, request before publish")
    seen = [q for q in prov if q["obs_frame_seq0"] in by_seq]
    check(len(seen) > 0 and all(by_seq[q["obs_frame_seq0"]]["capture_ns"] == q["obs_capture_ns"]
                                for q in seen),
          f"the frames chunks were computed from are in the file with their stamps ({len(seen)})")

    # The episode started mid-run: its snapshot makes the replay bit-identical.
    rp = subprocess.run([DRIFTD, "--replay", path], capture_output=True, text=True)
    try:
        r = json.loads(rp.stdout)
    except ValueError:
        r = {"error": rp.stdout + rp.stderr}
    check(rp.returncode == 0 and r.get("bit_identical") and r.get("from_activation") is False
          and r.get("restored_snapshot") and r.get("ticks", 0) > 1000
          and r.get("chunks_not_replayable") == 0,
          f"the mid-run episode replays bit-identical from its snapshot "
          f"({ {k: r.get(k) for k in ('ticks', 'differing_ticks', 'first_difference_tick', 'snapshot_error', 'chunks_not_replayable', 'error')} })")

    if failures:
        print(f"{len(failures)} check(s) failed; files kept in {tmp}")
        return 1
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
