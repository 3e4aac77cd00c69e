"""Untrained (random, seeded) DrifOv head sized for a driftd robot config.

Used by the build to give the asynchronous-worker tests a real head to run (the trained demo
model of the simulated arm lives under models/). The stats map each joint's position limits
to [-1, 1] (min_max with clip 1), for the state (measured positions) and the actions (joint
position targets), so every output lies inside the joint limits.

    /usr/bin/python3 tools/reference/make_demo_model.py --config config/sim.yaml --out DIR \
        [--blocks 2 --d-model 64 --seed 1]
"""
import argparse
import json
import math
import os

import torch
import yaml

import drifov_reference as ref
from export_safetensors import export_head


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--blocks", type=int, default=2)
    ap.add_argument("--d-model", type=int, default=64)
    ap.add_argument("--vl-dim", type=int, default=32)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    cfg = yaml.safe_load(open(args.config))
    joints = cfg["robot"]["joints"]
    horizon = int(cfg["queue"].get("horizon", 40))
    lo = [float(j["position_limits"][0]) for j in joints]
    hi = [float(j["position_limits"][1]) for j in joints]
    n = len(joints)
    os.makedirs(args.out, exist_ok=True)
    group = {"name": "arm", "mode": "min_max", "clip": 1.0, "min": lo, "max": hi}
    with open(os.path.join(args.out, "stats.json"), "w") as f:
        json.dump({"state": [group], "action": [group]}, f, indent=1)
    d = args.d_model
    c = ref.DrifOvConfig(n_blocks=args.blocks, d_model=d, n_heads=4, ffn_dim=4 * d, horizon=horizon,
                         max_state_dim=max(n, 8), max_action_dim=max(n, 8), vl_dim=args.vl_dim,
                         n_embodiments=1, state_hidden=d, decoder_hidden=d)
    torch.manual_seed(args.seed)
    model = ref.DrifOvHead(c).eval()
    gen = torch.Generator().manual_seed(args.seed)
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(torch.randn(p.shape, generator=gen) * (0.5 / math.sqrt(max(1, p.shape[-1]))))
    export_head(model, os.path.join(args.out, "head.safetensors"), "F32")


if __name__ == "__main__":
    main()
