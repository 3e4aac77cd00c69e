"""tools/drift_vision.py as the backbone of a running driftd (docs/vision.md).

drift-vision captures a synthetic camera, driftd runs the trained DrifOv head on
`policy.features.source: shm` (both real processes); this process reads the observation board, computes features from the frames (a fixed
numpy projection of patch means, standing in for a GPU backbone) and writes them to the
feature board every 0.4 s. The head runs on exactly these features, and reuses its K/V cache
while their sequence number does not change (driftd counts both).

Usage: test_python_backbone.py DRIFTD SOURCE_DIR DRIFT_VISION
"""
import json
import os
import subprocess
import sys
import tempfile
import time
import unittest

import numpy as np

DRIFTD = sys.argv[1] if len(sys.argv) > 1 else "build/daemon/driftd"
SOURCE = sys.argv[2] if len(sys.argv) > 2 else "."
VISION = sys.argv[3] if len(sys.argv) > 3 else "build/vision/drift-vision"
sys.path.insert(0, os.path.join(SOURCE, "tools"))
import drift_vision as dv  # noqa: E402


def config(shm):
    with open(os.path.join(SOURCE, "config", "sim.yaml")) as f:
        text = f.read()
    m = os.path.join(SOURCE, "models", "sim-demo")
    return text[: text.index("\npolicy:") + 1] + f"""cameras:
  - {{name: front, source: {{type: pattern}}, width: 160, height: 120, fps: 30,
     preprocess: {{width: 32, height: 32}}, max_staleness_s: 1.0}}
policy:
  source: builtin
  features:
    source: shm
    instruction: reach the goal
    max_tokens: 16
    max_observation_age_s: 1.5
  builtin:
    planner: head
    model: {{weights: {m}/head.safetensors, stats: {m}/stats.json}}
    trigger: {{mode: period, period_steps: 5}}
"""


def features(img, dim, rng_matrix):
    """8 image tokens (mean of 8 horizontal bands, projected) + 2 text tokens."""
    x = img.astype(np.float32) / 255.0
    bands = x.reshape(8, -1, x.shape[1], 3).mean(axis=(1, 2))  # [8, 3]
    img_tok = np.tanh(bands @ rng_matrix[:3])                   # [8, dim]
    txt_tok = np.tile(np.sin(np.arange(dim, dtype=np.float32) * 0.1), (2, 1))
    tokens = np.concatenate([img_tok, txt_tok]).astype(np.float32)
    return tokens, np.array([1] * 8 + [0] * 2, np.uint8), np.ones(10, np.uint8)


class PythonBackbone(unittest.TestCase):
    def test_head_runs_on_python_features_and_reuses_its_cache(self):
        tmp = tempfile.mkdtemp(prefix="drift-vis-py-")
        shm = f"/drift-vis-py-{os.getpid()}"
        cfg = os.path.join(tmp, "py.yaml")
        with open(cfg, "w") as f:
            f.write(config(shm))
        report = os.path.join(tmp, "report.json")
        log = open(os.path.join(tmp, "driftd.log"), "w")
        d = subprocess.Popen([DRIFTD, "--config", cfg, "--shm-name", shm, "--duration", "6",
                              "--report-json", report, "--no-status"],
                             stdout=log, stderr=subprocess.STDOUT)
        vlog = open(os.path.join(tmp, "drift-vision.log"), "w")
        v = subprocess.Popen([VISION, "--config", cfg, "--shm-name", shm],
                             stdout=vlog, stderr=subprocess.STDOUT)
        try:
            obs = feat = None
            for _ in range(1000):
                try:
                    obs = obs or dv.ObservationBoard.open(shm + ".obs")
                    feat = feat or dv.FeatureBoard.open(shm + ".feat")
                    break
                except (FileNotFoundError, dv.LayoutError):
                    time.sleep(0.01)
            self.assertIsNotNone(feat, "driftd did not create its boards")
            self.assertEqual(obs.cameras, ["front"])
            self.assertEqual(obs.read_instruction(), "reach the goal")
            proj = np.random.default_rng(0).standard_normal((8, feat.dim)).astype(np.float32)
            written = {}
            t_end = time.monotonic() + 4.5
            while time.monotonic() < t_end:
                r = obs.read_latest(0)
                if r is None:
                    time.sleep(0.01)
                    continue
                meta, img = r
                tok, img_mask, valid = features(img, feat.dim, proj)
                seq = feat.write(tok, img_mask, valid, [meta])
                written[seq] = meta["frame_seq"]
                time.sleep(0.4)
            self.assertEqual(d.wait(90), 0, open(log.name).read())
            v.terminate()
            self.assertEqual(v.wait(30), 0, open(vlog.name).read())
        finally:
            for p in (d, v):
                if p.poll() is None:
                    p.kill()
                    p.wait()
            log.close()
            vlog.close()
        r = json.load(open(report))
        w = r["driftd"]["worker"]
        used = w["features"]["used"]
        self.assertGreaterEqual(len(written), 5)
        self.assertGreaterEqual(w["published"], 5)
        self.assertEqual(w["plan_errors"], 0)
        self.assertEqual(w["features"]["skipped_rejected"], 0)
        # K/V reuse: every request on an already seen feature seq is a cache hit.
        self.assertGreaterEqual(w["feature_cache_hits"], used - len(written))
        self.assertGreater(w["feature_cache_hits"], 0)
        # The head ran on these features: every chunk names a sequence this process wrote,
        # and the frame it was computed from.
        self.assertTrue(w["recent_chunks"])
        for c in w["recent_chunks"]:
            self.assertIn(c["feature_seq"], written)
            self.assertEqual(c["frame_seq0"], written[c["feature_seq"]])
        self.assertEqual(r["telemetry"]["faults"], 0)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
