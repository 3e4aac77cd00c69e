#!/usr/bin/python3
"""End-to-end latency on the simulated robot: frame captured -> chunk published.

Runs driftd and drift-vision (real processes) with a synthetic camera (640x480 at 30 fps, letterboxed to the
encoder's 224x224), the built-in vision encoder and the trained DrifOv head, re-planning every
`--period` steps, and reads the provenance of the published chunks from its report
(driftd.worker.recent_chunks, docs/vision.md):
    capture -> request   request_ns - obs_capture_ns  (frame age when the request starts:
                         preprocessing, encoder, waiting for the next request slot)
    request -> publish   publish_ns - request_ns      (the head, stitching, publication)
    capture -> publish   publish_ns - obs_capture_ns
Medians and p90 over the last 64 chunks of each run; several runs side by side.

Usage: tests/bench/vision/e2e_latency.py [--driftd build/daemon/driftd] [--runs 3]
           [--duration 12] [--period 5] [--json OUT]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))


def config(period):
    with open(os.path.join(REPO, "config", "sim.yaml")) as f:
        text = f.read()
    m = os.path.join(REPO, "models")
    return text[: text.index("\npolicy:") + 1] + f"""cameras:
  - {{name: front, source: {{type: pattern}}, width: 640, height: 480, fps: 30,
     preprocess: {{width: 224, height: 224, resize: letterbox}}, max_staleness_s: 0.5}}
policy:
  source: builtin
  features:
    source: builtin
    instruction: reach the goal
    max_observation_age_s: 1.0
    builtin: {{weights: {m}/vision-demo/encoder.safetensors, rate_hz: 30}}
  builtin:
    planner: head
    model: {{weights: {m}/sim-demo/head.safetensors, stats: {m}/sim-demo/stats.json}}
    trigger: {{mode: period, period_steps: {period}}}
"""


def pct(v, p):
    v = sorted(v)
    return v[min(len(v) - 1, int(round(p / 100.0 * (len(v) - 1))))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--driftd", default=os.path.join(REPO, "build", "daemon", "driftd"))
    ap.add_argument("--drift-vision", dest="vision",
                    default=os.path.join(REPO, "build", "vision", "drift-vision"))
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--duration", type=float, default=12)
    ap.add_argument("--period", type=int, default=5)
    ap.add_argument("--json")
    a = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="drift-e2e-")
    cfg = os.path.join(tmp, "e2e.yaml")
    with open(cfg, "w") as f:
        f.write(config(a.period))
    rows = []
    for run in range(a.runs):
        rep = os.path.join(tmp, f"r{run}.json")
        shm = f"/drift-e2e-{os.getpid()}-{run}"
        vrep = os.path.join(tmp, f"v{run}.json")
        # The cameras and the encoder run in drift-vision, beside driftd (docs/vision.md).
        v = subprocess.Popen([a.vision, "--config", cfg, "--shm-name", shm, "--report-json", vrep],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        p = subprocess.run([a.driftd, "--config", cfg, "--duration", str(a.duration),
                            "--report-json", rep, "--shm-name", shm, "--no-status"],
                           capture_output=True, text=True)
        v.terminate()
        _, verr = v.communicate(timeout=60)
        if p.returncode != 0:
            sys.exit(f"driftd failed ({p.returncode}):\n{p.stdout}\n{p.stderr}")
        if v.returncode != 0:
            sys.exit(f"drift-vision failed ({v.returncode}):\n{verr}")
        r = json.load(open(rep))
        ch = r["driftd"]["worker"]["recent_chunks"]
        cap_req = [(c["request_ns"] - c["obs_capture_ns"]) / 1e3 for c in ch]
        req_pub = [(c["publish_ns"] - c["request_ns"]) / 1e3 for c in ch]
        cap_pub = [(c["publish_ns"] - c["obs_capture_ns"]) / 1e3 for c in ch]
        enc = json.load(open(vrep))["drift_vision"]["vision"]["encoder"]
        row = dict(run=run, chunks=len(ch), published=r["driftd"]["worker"]["published"],
                   underruns=r["telemetry"]["underruns"],
                   capture_to_request_us=(statistics.median(cap_req), pct(cap_req, 90)),
                   request_to_publish_us=(statistics.median(req_pub), pct(req_pub, 90)),
                   capture_to_publish_us=(statistics.median(cap_pub), pct(cap_pub, 90)),
                   encoder_last_us=enc["last_encode_us"], encoder_max_us=enc["max_encode_us"],
                   encodings=enc["encodings"])
        rows.append(row)
        print(f"run {run}: {len(ch)} chunks; capture->request median {row['capture_to_request_us'][0]:.0f} us "
              f"(p90 {row['capture_to_request_us'][1]:.0f}); request->publish median "
              f"{row['request_to_publish_us'][0]:.0f} us (p90 {row['request_to_publish_us'][1]:.0f}); "
              f"capture->publish median {row['capture_to_publish_us'][0]:.0f} us "
              f"(p90 {row['capture_to_publish_us'][1]:.0f}); encoder last {enc['last_encode_us']} us, "
              f"max {enc['max_encode_us']} us; underruns {row['underruns']}")
    med = statistics.median(r["capture_to_publish_us"][0] for r in rows)
    print(f"median over runs: capture->publish {med:.0f} us")
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
