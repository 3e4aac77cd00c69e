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


def make_check_mujoco(model_dir, cfg, val):
    """check.json of a MuJoCo head (data.source: hdf5): two requests from a held-out demo —
    its first step with no prefix, and a step 60 steps later with the first request's rows
    3..7 as a 5-row prefix and offset 2. Each case holds the cube pose, its observation
    vector (docs/mujoco_features.md: the C++ test encodes it with the sim token formula),
    the state and the reference's chunk in joint units (normalize -> head -> unnormalize ->
    hard prefix copy, as the C++ head does)."""
    import torch
    import batched_head as bh
    import mujoco_features as mf
    import normalizer_reference as nref
    from load_head import load_head
    model = load_head(os.path.join(model_dir, "head.safetensors"))
    with open(os.path.join(model_dir, "stats.json")) as f:
        stats = json.load(f)
    c = model.c
    feats = cfg["features"]
    H, J = c.horizon, val.J
    # The poses and states of the held-out demos, back in joint units.
    s_phys = nref.unnormalize(stats["state"], val.state[:, :J].numpy()).astype(np.float64)

    def predict(k, q, prefix, L, off):
        o = val.obs[k]
        tok, is_img, valid = mf.encode_obs(o, c.vl_dim, 0, feats["image_tokens"],
                                           feats["text_tokens"])
        st = torch.zeros(1, c.max_state_dim)
        st[0, :J] = torch.from_numpy(nref.normalize(stats["state"], q[None]))
        p = torch.zeros(1, H, c.max_action_dim)
        m = torch.zeros(1, H, c.max_action_dim)
        if L > 0:
            p[0, :L, :J] = torch.from_numpy(nref.normalize(stats["action"], prefix[:L]))
            m[0, :L, :J] = 1.0
        with torch.no_grad():
            mem = bh.memory_kv(model, torch.from_numpy(tok)[None],
                               torch.from_numpy(is_img)[None], torch.from_numpy(valid)[None])
            y = bh.forward(model, mem, st, p, m, torch.tensor([L]), torch.tensor([off]),
                           torch.zeros(1, H, c.max_action_dim), torch.zeros(1))
        out = nref.unnormalize(stats["action"], y[0, :, :J].numpy()).astype(np.float64)
        if L > 0:
            out[:L] = prefix[:L]
        return out

    k0 = 0  # the first held-out demo's first step: cube at rest at its start pose
    k1 = min(60, val.n - 1)
    first = predict(k0, s_phys[k0], None, 0, 0)
    prefix = first[3:8]
    second = predict(k1, s_phys[k1], prefix, 5, 2)
    case = lambda name, k, pre, L, off, exp: {
        "name": name, "cube_pose": val.cube_pose[k].tolist(), "obs": val.obs[k].tolist(),
        "state": s_phys[k].tolist(), "prefix": pre, "prefix_len": L, "offset": off,
        "expected": exp.tolist()}
    out = {"features": "mujoco", "task_id": 0, "image_tokens": feats["image_tokens"],
           "text_tokens": feats["text_tokens"], "horizon": H,
           "cases": [case("start", k0, [], 0, 0, first),
                     case("prefix", k1, prefix.tolist(), 5, 2, second)]}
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
