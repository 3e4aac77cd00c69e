"""Closed-loop evaluation in the Python simulator (the same dynamics, scene and goals as the
training data; not driftd).

    /usr/bin/python3 tools/reference/train/evaluate.py --config tools/reference/train/demo.yaml \
        --heads models/sim-demo models/sim-demo-mse models/sim-demo-self --out eval.json

Every policy drives a batch of simulated arms from the same initial poses (seeded) for a
fixed number of action steps. A head is called every `replan` steps with the current goal's
tokens and the measured joint positions and its chunk is executed open loop until the next
call (rows interpolated by the executor's tick path). With `prefix > 0` the call emulates
the asynchronous worker: the first `prefix` rows of the new chunk are the committed rows of
the running chunk (copied exactly), the execution offset is `offset`, and the head only
generates the suffix. The scripted expert runs in the same loop (it replans only when the
goal advances).

Metrics per policy: success = all goals of one scene cycle reached within the episode;
clean success = success without ever entering a keep-out zone (the midpoint of the straight
path between consecutive goals, which both expert routes avoid and their average crosses);
goals reached per episode; fraction of finished segments that entered a keep-out zone.
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))

import batched_head as bh  # noqa: E402
import normalizer_reference as nref  # noqa: E402
from expert import (Expert, SceneSpec, SceneTracker, initial_poses, min_jerk,  # noqa: E402
                    route_direction)
from load_head import load_head  # noqa: E402
from sim_dynamics import SimArm, load_robot_params  # noqa: E402
from sim_features import sim_tokens  # noqa: E402
from train import REPO, load_config, use_openblas  # noqa: E402


class HeadPolicy:
    """A shipped head (head.safetensors + stats.json) used as the runtime uses it."""

    def __init__(self, folder, spec, feats):
        self.model = load_head(os.path.join(folder, "head.safetensors"))
        with open(os.path.join(folder, "stats.json")) as f:
            self.stats = json.load(f)
        c = self.model.c
        self.c = c
        toks = [sim_tokens(g, c.vl_dim, spec.task_id, feats["image_tokens"],
                           feats["text_tokens"]) for g in spec.goals]
        self.vl = torch.from_numpy(np.stack([t[0] for t in toks]))
        self.is_image = torch.from_numpy(toks[0][1])
        self.valid = torch.from_numpy(toks[0][2])

    @torch.no_grad()
    def predict(self, goal_idx, q, prefix, L, offset):
        """q [B, J] physical; prefix [B, H, J] physical (rows < L used). Returns [B, H, J]."""
        c = self.c
        B, J = q.shape
        H = c.horizon
        s = torch.zeros(B, c.max_state_dim)
        s[:, :J] = torch.from_numpy(nref.normalize(self.stats["state"], q))
        p = torch.zeros(B, H, c.max_action_dim)
        m = torch.zeros(B, H, c.max_action_dim)
        if L > 0:
            p[:, :L, :J] = torch.from_numpy(nref.normalize(self.stats["action"], prefix[:, :L]))
            m[:, :L, :J] = 1.0
        vl = self.vl[goal_idx]
        mem = bh.memory_kv(self.model, vl, self.is_image.expand(B, -1), self.valid.expand(B, -1))
        Lt = torch.full((B,), L, dtype=torch.long)
        ot = torch.full((B,), offset, dtype=torch.long)
        y = bh.forward(self.model, mem, s, p, m, Lt, ot, torch.zeros(B, H, c.max_action_dim),
                       torch.zeros(B))
        out = nref.unnormalize(self.stats["action"], y[:, :, :J].numpy()).astype(np.float64)
        if L > 0:
            out[:, :L] = prefix[:, :L]  # hard prefix copy in physical units
        return out


def route_commitment(policy, spec, params):
    """Mode-averaging diagnostic on the multimodal observations themselves: at rest on goal
    i-1 with the scene at goal i (where the expert goes either way with probability 1/2), the
    head's chunk is projected on the detour direction n of the segment. Returns, per
    segment, the detour of the chunk's last row divided by the expert's (delta sin(pi
    sigma)): +-1 = follows one route, 0 = the average of the two (the straight path)."""
    G = len(spec.goals)
    prev = np.roll(spec.goals, 1, axis=0)
    ex = Expert(spec, params, G, np.random.default_rng(0))
    ex.start_segments(np.ones(G, bool), prev, spec.goals, 0)
    H = policy.c.horizon
    sig = min_jerk((H - 1) / ex.T)
    expert_detour = spec.route_offset * np.sin(np.pi * sig)
    chunk = policy.predict(np.arange(G), prev, None, 0, 0)
    n = route_direction(spec.goals - prev)
    detour = np.einsum("gj,gj->g", chunk[:, -1] - prev, n)
    return (detour / expert_detour).tolist()


def run(policy, spec, params, episodes, steps, seeds, replan=10, prefix=0, offset=0):
    """Runs `episodes` episodes per seed (initial poses drawn from each seed), all in one
    batch; returns the metrics per seed."""
    poses = [initial_poses(spec, params, episodes, np.random.default_rng(s)) for s in seeds]
    q0 = np.concatenate(poses)
    batch = q0.shape[0]
    rng = np.random.default_rng(seeds[0])
    arm = SimArm(params, batch, seed=int(rng.integers(1 << 31)), q0=q0)
    scene = SceneTracker(spec, batch, params.action_hz)
    expert = Expert(spec, params, batch, rng) if policy == "expert" else None
    H = 40 if expert is not None else policy.c.horizon
    chunk, start = None, 0
    cycle_step = np.full(batch, -1)
    for k in range(steps):
        q = arm.read()
        adv = scene.update(q)
        done = (scene.reached >= len(spec.goals)) & (cycle_step < 0)
        cycle_step[done] = k
        if expert is not None:
            if k == 0:
                adv[:] = True
            expert.start_segments(adv, q, scene.goal(), k)
            rows = expert.plan(np.array([k, k + 1]))
            arm.run_step(rows[:, 0], rows[:, 1])
            continue
        if chunk is None or k - start >= replan or k - start >= H - 1:
            L = 0
            pre = None
            if chunk is not None and prefix > 0:
                L = min(prefix, H - 1 - (k - start))
                pre = np.zeros((batch, H, q.shape[1]))
                pre[:, :L] = chunk[:, k - start:k - start + L]
            chunk = policy.predict(scene.goal_idx, q, pre, L, min(offset, L))
            start = k
        i = k - start
        arm.run_step(chunk[:, i], chunk[:, i + 1] if i + 1 < H else None)
    G = len(spec.goals)
    out = []
    for n in range(len(seeds)):
        sl = slice(n * episodes, (n + 1) * episodes)
        success = scene.reached[sl] >= G
        cyc = cycle_step[sl]
        out.append({"success": float(success.mean()),
                    "clean_success": float((success & (scene.keepout_hits[sl] == 0)).mean()),
                    "goals_reached_mean": float(scene.reached[sl].mean()),
                    "keepout_segments": int(scene.keepout_segments[sl].sum()),
                    "segments": int(scene.reached[sl].sum()),
                    "cycle_time_s": [float(c) / params.action_hz for c in cyc[cyc >= 0]]})
    return out


def main():
    use_openblas()
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True)
    ap.add_argument("--heads", nargs="*", default=[])
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("--seeds", type=int, nargs="*", default=[101, 202, 303])
    ap.add_argument("--steps", type=int, default=800)
    ap.add_argument("--replan", type=int, default=10)
    ap.add_argument("--prefix", type=int, default=0)
    ap.add_argument("--offset", type=int, default=0)
    ap.add_argument("--tolerance", type=float,
                    help="override scene.goal_tolerance (rad, max over joints)")
    ap.add_argument("--out")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = load_config(args.config)
    params = load_robot_params(os.path.join(REPO, cfg["robot_config"]))
    spec = SceneSpec.from_dict(cfg["scene"])
    if args.tolerance is not None:
        spec.goal_tolerance = args.tolerance
    pols = [("expert", "expert")] + [(h, HeadPolicy(h, spec, cfg["features"]))
                                     for h in args.heads]
    results = {}
    for name, pol in pols:
        t0 = time.time()
        per_seed = run(pol, spec, params, args.episodes, args.steps, args.seeds, args.replan,
                       args.prefix, args.offset)
        cyc = [c for r in per_seed for c in r["cycle_time_s"]]
        agg = {"episodes": args.episodes * len(args.seeds),
               "success": float(np.mean([r["success"] for r in per_seed])),
               "clean_success": float(np.mean([r["clean_success"] for r in per_seed])),
               "goals_reached_mean": float(np.mean([r["goals_reached_mean"] for r in per_seed])),
               "keepout_segment_rate": sum(r["keepout_segments"] for r in per_seed) /
               max(1, sum(r["segments"] for r in per_seed)),
               "cycle_time_s_mean": float(np.mean(cyc)) if cyc else None,
               "per_seed_success": [r["success"] for r in per_seed],
               "per_seed_clean_success": [r["clean_success"] for r in per_seed]}
        if name != "expert":
            agg["route_commitment"] = route_commitment(pol, spec, params)
        results[name] = agg
        print(f"eval: {name}: {json.dumps(agg)} ({time.time() - t0:.0f} s)", flush=True)
    results["_setup"] = vars(args)
    if args.out:
        with open(args.out, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
