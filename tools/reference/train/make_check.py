"""Writes <model>/check.json: requests for the shipped head and the chunks the PyTorch
reference returns for them (normalize -> head -> unnormalize -> hard prefix copy, as the
C++ head does). tests/unit/policy/head/trained_head_test.cpp computes the same requests' tokens in
C++ from docs/sim_features.md and compares the C++ head's output with these chunks.

    /usr/bin/python3 tools/reference/train/make_check.py --model models/sim-demo \
        --config tools/reference/train/demo.yaml
"""
import argparse
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))
from evaluate import HeadPolicy  # noqa: E402
from expert import SceneSpec  # noqa: E402
from train import load_config  # noqa: E402


def make_check(model_dir, cfg):
    spec = SceneSpec.from_dict(cfg["scene"])
    feats = cfg["features"]
    pol = HeadPolicy(model_dir, spec, feats)
    H = pol.c.horizon
    q_start = spec.goals[-1]  # the sim's initial pose, scene at goal 0
    first = pol.predict(np.array([0]), q_start[None], None, 0, 0)[0]
    q_mid = 0.5 * (spec.goals[0] + spec.goals[1]) + 0.05
    prefix = np.zeros((1, H, q_start.shape[0]))
    prefix[0, :5] = first[3:8]
    second = pol.predict(np.array([1]), q_mid[None], prefix, 5, 2)[0]
    cases = [
        {"name": "start_goal0", "goal": spec.goals[0].tolist(), "state": q_start.tolist(),
         "prefix": [], "prefix_len": 0, "offset": 0, "expected": first.tolist()},
        {"name": "prefix_goal1", "goal": spec.goals[1].tolist(), "state": q_mid.tolist(),
         "prefix": prefix[0, :5].tolist(), "prefix_len": 5, "offset": 2,
         "expected": second.tolist()},
    ]
    out = {"task_id": spec.task_id, "image_tokens": feats["image_tokens"],
           "text_tokens": feats["text_tokens"], "horizon": H, "cases": cases}
    with open(os.path.join(model_dir, "check.json"), "w") as f:
        json.dump(out, f, indent=1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--config", required=True)
    args = ap.parse_args()
    make_check(args.model, load_config(args.config))


if __name__ == "__main__":
    main()
