"""Reference trainer of the DrifOv head on the simulated arm (issue 9).

    /usr/bin/python3 tools/reference/train/train.py \
        --config tools/reference/train/demo.yaml --out models/sim-demo

Generates expert demonstrations on the Python port of the simulated robot, trains a small
DrifOvHead (tools/reference/drifov_reference.py) with the seed report's objective (IDP
potential with geometry weighting, overlap-aware suffix training, boundary terms) or with
the direct MSE baseline, and writes into --out:

  head.safetensors   the weights (export_safetensors.export_head), read by the C++ head
  stats.json         normalization statistics computed from the training data
  scene.yaml         the scene the head was trained on (for policy.builtin.scene)
  train_config.json  the resolved configuration
  loss_curve.csv     step, losses, validation error
  loss_curve.png     the same, as a plot
  check.json         two requests and the reference's chunks, for the C++ parity test

Everything is seeded from `seed` in the config: the same command gives the same files on
the same machine and thread count (`threads`).
"""
import argparse
import copy
import csv
import json
import math
import os
import sys
import time

import numpy as np
import torch
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))

# Debian's torch calls the generic libblas.so.3, whose alternative may point to the reference
# BLAS (several times slower than OpenBLAS on this model). Re-run under Debian's OpenBLAS
# when it is installed and not already in use; nothing changes for the rest of the system.
_OPENBLAS = "/usr/lib/x86_64-linux-gnu/openblas-pthread/libblas.so.3"


def use_openblas():
    if os.path.exists(_OPENBLAS) and _OPENBLAS not in os.environ.get("LD_PRELOAD", ""):
        env = dict(os.environ, LD_PRELOAD=_OPENBLAS, OPENBLAS_NUM_THREADS="1")
        os.execve(sys.executable, [sys.executable] + sys.argv, env)
REPO = os.path.dirname(os.path.dirname(os.path.dirname(HERE)))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))

from drifov_reference import DrifOvConfig, DrifOvHead  # noqa: E402
from export_safetensors import export_head  # noqa: E402

import batched_head as bh  # noqa: E402
import dataset as ds  # noqa: E402
import losses as L  # noqa: E402
import mujoco_train as mt  # noqa: E402
from expert import SceneSpec  # noqa: E402
from sim_dynamics import load_robot_params  # noqa: E402


def load_config(path):
    """YAML config; `base: other.yaml` (relative to this file) is loaded first and this file's
    keys are merged over it (dicts recursively)."""
    with open(path) as f:
        cfg = yaml.safe_load(f)
    base = cfg.pop("base", None)
    if base is None:
        return cfg
    merged = load_config(os.path.join(os.path.dirname(path), base))

    def merge(a, b):
        for k, v in b.items():
            a[k] = merge(a.get(k, {}), v) if isinstance(v, dict) and isinstance(a.get(k), dict) \
                else copy.deepcopy(v)
        return a
    return merge(merged, cfg)


def smooth_pos_emb(H, d):
    """Initial row embeddings that vary smoothly with the row h (init.pos_emb: smooth): a
    cosine basis over the chunk, column 2k = a_k cos(pi k (h + 1/2) / H), 2k+1 = a_k sin(...),
    a_k = sqrt(2) / (1 + k / 4). The suffix rows of a request differ only by this embedding
    (the action seed is zero), so nn.Embedding's N(0, 1) init starts every row as an
    independent function — row-to-row jitter that the executor turns into accelerations (x
    rate^2) far above the robot's limits. A training choice: the parameter is still learned
    and exported as before."""
    h = torch.arange(H, dtype=torch.float64).view(H, 1) + 0.5
    k = torch.arange(d // 2, dtype=torch.float64).view(1, -1)
    a = 2.0 ** 0.5 / (1.0 + k / 4.0)
    ang = torch.pi * k * h / H
    out = torch.zeros(H, d, dtype=torch.float64)
    out[:, 0::2][:, :k.shape[1]] = a * torch.cos(ang)
    out[:, 1::2][:, :k.shape[1]] = a * torch.sin(ang)
    return out.float()


class Trainer:
    def __init__(self, cfg, data, val, stats=None, goals=None):
        self.cfg = cfg
        tc = cfg["train"]
        self.tc = tc
        self.data, self.val = data, val
        self.stats, self.goals = stats, goals
        self.gen = torch.Generator().manual_seed(int(cfg["seed"]))
        self.model = DrifOvHead(DrifOvConfig(**model_config(cfg)))
        if cfg.get("init", {}).get("pos_emb") == "smooth":
            with torch.no_grad():
                self.model.pos_emb.weight.copy_(smooth_pos_emb(*self.model.pos_emb.weight.shape))
        # Exponential moving average of the weights (train.ema, 0 = off): what is validated
        # and exported. A training-procedure choice; the objective is unchanged.
        self.ema_decay = float(tc.get("ema", 0.0))
        self.ema = copy.deepcopy(self.model) if self.ema_decay > 0 else None
        if self.ema is not None:
            self.ema.eval()  # the exported weights: never with dropout
            for p in self.ema.parameters():
                p.requires_grad_(False)
        self.model.train()
        self.limits = None
        self.opt = torch.optim.AdamW(self.model.parameters(), lr=tc["lr"],
                                     weight_decay=tc.get("weight_decay", 0.0))
        self.running_var = L.RunningVariance(tc["geometry"].get("running_momentum", 0.99))
        self.H = cfg["model"]["horizon"]
        self.wall_start, self.wall_seconds = 0.0, None

    def set_wall_budget(self, start, seconds):
        """train.lr_wall_schedule: the cosine runs over `seconds` of wall time from `start`
        (time.time()) as well as over train.steps (Trainer.lr_at)."""
        self.wall_start, self.wall_seconds = start, seconds

    def wall_frac(self):
        if self.wall_seconds is None:
            return 0.0
        return (time.time() - self.wall_start) / max(1e-9, self.wall_seconds)

    @property
    def export_model(self):
        """The weights that are validated and exported: the EMA when enabled."""
        return self.ema if self.ema is not None else self.model

    def update_ema(self, it):
        if self.ema is None:
            return
        # Warm-up of the decay (short runs are not dominated by the initial weights).
        d = min(self.ema_decay, (1.0 + it) / (10.0 + it))
        with torch.no_grad():
            pe = list(self.ema.parameters())
            torch._foreach_mul_(pe, d)
            torch._foreach_add_(pe, list(self.model.parameters()), alpha=1.0 - d)

    def lr_at(self, step, wall_frac=0.0):
        """Linear warm-up, then cosine decay to `lr_min_frac` (default 10 %) of the peak.
        wall_frac: the share of the wall-clock budget spent (train.lr_wall_schedule); the
        cosine follows whichever of steps and wall time is further along, so a run that its
        deadline (train.max_wall_s) stops ends at the floor instead of at a high rate."""
        tc = self.tc
        warm = tc.get("warmup_steps", 50)
        if step < warm:
            return tc["lr"] * (step + 1) / warm
        x = min(1.0, max((step - warm) / max(1, tc["steps"] - warm), wall_frac))
        lo = float(tc.get("lr_min_frac", 0.1))
        return tc["lr"] * (lo + (1.0 - lo) * 0.5 * (1 + math.cos(math.pi * x)))

    def model_prefix(self, idx, a_star, prefix, Lb):
        """Option: replace the prefix of some samples by rows of the model's own proposal
        for an earlier observation of the same episode (the seed's deployment gap). The
        earlier step is k - s with s in 1 .. H - L, so rows s .. s+L-1 of that chunk are
        the rows for steps k .. k+L-1."""
        p = self.tc["overlap"].get("model_prefix_prob", 0.0)
        if p <= 0.0:
            return prefix
        B = idx.shape[0]
        d = self.data
        use = (torch.rand(B, generator=self.gen) < p) & (Lb > 0)
        span = (self.H - Lb).clamp_min(1)
        s = 1 + (torch.rand(B, generator=self.gen) * span).floor().long()
        s = torch.minimum(s, d.step[idx])  # stay inside the episode
        use &= s > 0
        if not bool(use.any()):
            return prefix
        j = idx[use] - s[use]
        b = d.batch(j)
        n = j.shape[0]
        with torch.no_grad():
            mem = bh.memory_kv(self.model, b["vl"], b["is_image"], b["tok_valid"])
            zeros = torch.zeros(n, self.H, a_star.shape[2])
            prev = bh.forward(self.model, mem, b["state"], zeros, zeros,
                              torch.zeros(n, dtype=torch.long), torch.zeros(n, dtype=torch.long),
                              zeros, torch.zeros(n))
        # Row h of the new chunk is row h + s of the previous one (rows past H: last row).
        rows = (torch.arange(self.H).view(1, -1) + s[use].view(-1, 1)).clamp_max(self.H - 1)
        shifted = prev[torch.arange(n).view(-1, 1), rows]
        out = prefix.clone()
        out[use] = shifted * b["valid"]
        return out

    def step(self, it):
        tc, H = self.tc, self.H
        self.model.train()  # dropout on (validation switches to eval and back)
        B = tc["batch"]
        idx = torch.randint(0, self.data.n, (B,), generator=self.gen)
        b = self.data.batch(idx)
        a_star, valid = b["chunk"], b["valid"]
        ov = tc["overlap"]
        if ov.get("enabled", True):
            Lb, off = L.sample_overlap(B, H, self.gen, ov["p_zero"])
        else:
            Lb = torch.zeros(B, dtype=torch.long)
            off = torch.zeros(B, dtype=torch.long)
        prefix = L.perturb_prefix(a_star, self.gen, ov["perturb_prob"], ov["sigma"], ov["clip"])
        prefix = self.model_prefix(idx, a_star, prefix, Lb)
        m = L.prefix_mask(valid, Lb)
        omega = L.suffix_mask(valid, m)
        prefix = prefix * m  # only committed coordinates are ever shown to the model

        mem = bh.memory_kv(self.model, b["vl"], b["is_image"], b["tok_valid"])
        zeros = torch.zeros_like(a_star)
        y = bh.forward(self.model, mem, b["state"], prefix, m, Lb, off, zeros, torch.zeros(B))
        y_hat = L.hard_prefix_copy(y, prefix, m)
        bw = tc["boundary"]
        boundary = L.boundary_terms(y_hat, a_star, valid, Lb, bw["action"], bw["velocity"],
                                    bw["accel"])
        mse = 2.0 * L.suffix_loss(y_hat, a_star, torch.zeros_like(a_star), omega)
        logs = {"proposal_mse": float(mse), "boundary": float(boundary)}
        # Suffix smoothness on the proposal (train.smoothness, off by default): counted with
        # the boundary terms in the loss, logged on its own.
        sm = tc.get("smoothness") or {}
        if sm.get("velocity", 0.0) or sm.get("accel", 0.0):
            smooth = L.smoothness_terms(y_hat, a_star, omega, float(sm.get("velocity", 0.0)),
                                        float(sm.get("accel", 0.0)))
            logs["smooth"] = float(smooth)
            boundary = boundary + smooth
        if tc["objective"] == "mse":
            loss = mse + boundary
        else:
            g = tc["geometry"]
            flat = a_star.flatten(1)
            if g.get("enabled", True):
                feats = L.observation_features(b["vl"], b["state"])
                ref = self.running_var.update(flat) if g["reference"] == "running" else None
                geo = L.geometry_excess(feats, flat, g["exclude_self"], ref,
                                        g.get("temperature", 1.0), g.get("eps", 1e-6),
                                        g.get("m_max"), g.get("min_ref_var")
                                        ).view_as(a_star) * valid
            else:
                geo = torch.zeros_like(a_star)
            t_star = tc["t_star"]
            eps = torch.randn(a_star.shape, generator=self.gen)
            seed = (a_star + (1.0 - t_star) * eps) * valid
            z = bh.forward(self.model, mem, b["state"], prefix, m, Lb, off, seed,
                           torch.full((B,), t_star))
            z_hat = L.hard_prefix_copy(z, prefix, m)
            e_y = L.suffix_loss(y_hat, a_star, geo, omega)
            e_z = L.suffix_loss(z_hat, a_star, geo, omega)
            loss = e_y + tc["lambda_prox"] * e_z + boundary
            logs.update({"E_y": float(e_y), "E_z": float(e_z),
                         "m_mean": float((geo * omega).sum() / omega.sum())})
        for gparam in self.opt.param_groups:
            gparam["lr"] = self.lr_at(it, self.wall_frac())
        self.opt.zero_grad(set_to_none=True)
        loss.backward()
        gn = torch.nn.utils.clip_grad_norm_(self.model.parameters(), tc.get("grad_clip", 1.0))
        self.opt.step()
        self.update_ema(it)
        logs["loss"] = float(loss)
        logs["grad_norm"] = float(gn)
        return logs

    def set_motion_limits(self, limits):
        """Velocity / acceleration limits (rad/s, rad/s^2 per joint) and the action rate, for
        validate_motion (mujoco_train.load_motion_limits)."""
        self.limits = limits

    @torch.no_grad()
    def validate_motion(self, n=512):
        """On held-out demos (empty prefix): max |chunk - label| per sample in joint units
        and the chunks' finite-difference velocity / acceleration against the robot's limits
        (mujoco_train.chunk_motion)."""
        model = self.export_model
        was = model.training
        model.eval()
        try:
            return mt.validate_motion(model, self.val, self.stats, self.limits, n)
        finally:
            model.train(was)

    @torch.no_grad()
    def validate(self, n=512):
        """Proposal error (normalized units, mean squared over the chunk) on held-out
        episodes with an empty prefix: the synchronous one-step path."""
        model = self.export_model
        was = model.training
        model.eval()
        try:
            return self._validate(model, n)
        finally:
            model.train(was)

    def _validate(self, model, n):
        g = torch.Generator().manual_seed(12345)
        idx = torch.randint(0, self.val.n, (n,), generator=g)
        b = self.val.batch(idx)
        mem = bh.memory_kv(model, b["vl"], b["is_image"], b["tok_valid"])
        zeros = torch.zeros_like(b["chunk"])
        zl = torch.zeros(n, dtype=torch.long)
        y = bh.forward(model, mem, b["state"], zeros, zeros, zl, zl, zeros, torch.zeros(n))
        v = b["valid"]
        return float(((y - b["chunk"]) ** 2 * v).sum() / v.sum())

    @torch.no_grad()
    def validate_goal(self, per_goal=16):
        """Precision where the task is decided: at rest near each goal (state = goal +
        N(0, 0.01^2) rad) with that goal's tokens and an empty prefix, the expert's chunk is
        the goal itself. Returns the mean over samples of the max |error| over the chunk's
        rows and joints, in rad (the scene's tolerance is a max over joints)."""
        if self.stats is None or self.goals is None:
            return None
        model = self.export_model
        model.eval()  # the EMA (sim configs always have one); dropout off
        d = self.val
        G, J = self.goals.shape
        rng = np.random.default_rng(54321)
        q = np.repeat(self.goals, per_goal, axis=0) + 0.01 * rng.standard_normal((G * per_goal, J))
        gi = torch.arange(G).repeat_interleave(per_goal)
        n = gi.shape[0]
        s = torch.zeros(n, d.state.shape[1])
        s[:, :J] = torch.from_numpy(ds.nref.normalize(self.stats["state"], q)).float()
        H, A = d.chunk.shape[1], d.chunk.shape[2]
        mem = bh.memory_kv(model, d.vl_table[gi], d.is_image.expand(n, -1),
                           d.tok_valid.expand(n, -1))
        zeros = torch.zeros(n, H, A)
        zl = torch.zeros(n, dtype=torch.long)
        y = bh.forward(model, mem, s, zeros, zeros, zl, zl, zeros, torch.zeros(n))
        a = ds.nref.unnormalize(self.stats["action"], y[:, :, :J].numpy().reshape(-1, J))
        err = np.abs(a.reshape(n, H, J) - np.repeat(self.goals, per_goal, axis=0)[:, None])
        return float(err.max(axis=(1, 2)).mean())


def plot_curve(rows, path, title):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("train: matplotlib missing (scripts/install-deps.sh installs it): no PNG")
        return
    steps = [r["step"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=110)
    for key, label in (("loss", "training loss (objective)"),
                       ("proposal_mse", "proposal suffix MSE (train batch)"),
                       ("val_mse", "proposal MSE, held-out episodes, L = 0"),
                       ("val_goal_maxerr_rad", "at rest on a goal: max |chunk - goal|, rad")):
        pts = [(r["step"], r[key]) for r in rows if r.get(key) is not None]
        if pts:
            ax.plot(*zip(*pts), label=label, marker="o" if key.startswith("val") else None,
                    ms=3, lw=1.2)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.set_ylabel("loss (normalized action units); error (rad)")
    ax.set_title(title)
    ax.set_xlim(0, max(steps))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def model_config(cfg):
    """cfg["model"] plus the largest execution offset the training samples (written into the
    head's metadata): overlap-aware training draws L in 0 .. H-1 and the offset in 0 .. L
    (losses.sample_overlap), so H - 1; without overlap training every offset is 0."""
    m = dict(cfg["model"])
    if "max_offset_steps" not in m:
        H = int(m.get("horizon", DrifOvConfig.horizon))
        overlap = cfg["train"].get("overlap", {}).get("enabled", False)
        m["max_offset_steps"] = H - 1 if overlap else 0
    return m


def build_data(cfg, data_path=None):
    """(train, val, stats, scene spec or None) for data.source sim (the default: the Python
    simulator's expert) or hdf5 (demonstrations recorded through driftd)."""
    mc = cfg["model"]
    if cfg["data"].get("source", "sim") == "hdf5":
        if data_path:
            cfg["data"]["path"] = data_path
        data, val, stats = mt.build_hdf5(cfg, REPO)
        return data, val, stats, None
    params = load_robot_params(os.path.join(REPO, cfg["robot_config"]))
    spec = SceneSpec.from_dict(cfg["scene"])
    # data.goal_hold_s: the hold time of the scene used to *record* the demonstrations
    # (default: the scene's). A longer hold records more samples at rest on the goal (label:
    # the goal itself) without changing what the expert does anywhere; the deployed scene
    # (scene.yaml) keeps its own hold time.
    data_spec = copy.deepcopy(spec)
    if cfg["data"].get("goal_hold_s") is not None:
        data_spec.goal_hold_s = float(cfg["data"]["goal_hold_s"])
    train_eps, val_eps = ds.build(data_spec, params, cfg["data"], mc["horizon"],
                                  int(cfg["seed"]))
    stats = ds.compute_stats(train_eps["state"], train_eps["chunk"])
    mk = lambda e: ds.DemoDataset(e, spec, stats, mc["vl_dim"], mc["max_state_dim"],
                                  mc["max_action_dim"], cfg["features"]["image_tokens"],
                                  cfg["features"]["text_tokens"])
    return mk(train_eps), mk(val_eps), stats, spec


def data_desc(cfg, data):
    if cfg["data"].get("source", "sim") == "hdf5":
        return f"{data.n_demos} demos of {cfg['data']['path']}"
    return f"{cfg['data']['episodes']} episodes"


def export_outputs(tr, stats, out, cfg):
    export_head(tr.export_model, os.path.join(out, "head.safetensors"), cfg.get("dtype", "F32"))
    with open(os.path.join(out, "stats.json"), "w") as f:
        json.dump(stats, f, indent=1)


def main():
    use_openblas()
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--steps", type=int, help="override train.steps (quick runs)")
    ap.add_argument("--data", help="override data.path (data.source: hdf5)")
    ap.add_argument("--max-wall-s", type=float, help="override train.max_wall_s")
    ap.add_argument("--seed", type=int, help="override seed (training seed; the held-out "
                    "split of data.source: hdf5 has its own data.split_seed)")
    args = ap.parse_args()
    cfg = load_config(args.config)
    if args.steps:
        cfg["train"]["steps"] = args.steps
    if args.seed is not None:
        cfg["seed"] = args.seed
    if args.max_wall_s:
        cfg["train"]["max_wall_s"] = args.max_wall_s
    torch.set_num_threads(int(cfg.get("threads", 2)))
    torch.manual_seed(int(cfg["seed"]))
    np.random.seed(int(cfg["seed"]))
    os.makedirs(args.out, exist_ok=True)
    t0 = time.time()

    data, val, stats, spec = build_data(cfg, args.data)
    t_data = time.time() - t0
    print(f"train: {data.n} samples ({data_desc(cfg, data)}), "
          f"{val.n} held-out; data {t_data:.1f} s", flush=True)

    tr = Trainer(cfg, data, val, stats, spec.goals if spec is not None else None)
    if spec is None:
        tr.set_motion_limits(mt.load_motion_limits(os.path.join(REPO, cfg["robot_config"])))
    n_params = sum(p.numel() for p in tr.model.parameters())
    print(f"train: {n_params} parameters, objective {cfg['train']['objective']}", flush=True)
    rows = []
    steps = cfg["train"]["steps"]
    every = cfg["train"].get("log_every", 25)
    acc = {}
    # train.max_wall_s (optional): a deadline for the whole run; when it passes, training
    # stops after the current step and the head is exported as at the end (the log and
    # train_config.json say at which step: train.stopped_at_step).
    max_wall = cfg["train"].get("max_wall_s")
    if max_wall and cfg["train"].get("lr_wall_schedule", False):
        # The schedule then depends on the machine's speed: not reproducible bit for bit,
        # meant for a run sized by its deadline (train.steps an upper bound).
        tr.set_wall_budget(time.time(), float(max_wall) - (time.time() - t0))
    for it in range(steps):
        if max_wall and time.time() - t0 > float(max_wall) and it > 0:
            print(f"train: max_wall_s {max_wall} reached: stopped after {it} of {steps} steps",
                  flush=True)
            cfg["train"]["stopped_at_step"] = it
            if not rows or rows[-1]["step"] != it:
                row = {"step": it, **{k: float(np.mean(v)) for k, v in acc.items()}}
                row["val_mse"] = tr.validate()
                row.update(tr.validate_motion() if spec is None else
                           {"val_goal_maxerr_rad": tr.validate_goal()})
                row["wall_s"] = time.time() - t0
                rows.append(row)
            break
        logs = tr.step(it)
        for k, v in logs.items():
            acc.setdefault(k, []).append(v)
        if (it + 1) % every == 0 or it == steps - 1:
            row = {"step": it + 1, **{k: float(np.mean(v)) for k, v in acc.items()}}
            acc = {}
            if (it + 1) % (every * 4) == 0 or it == steps - 1:
                row["val_mse"] = tr.validate()
                if spec is not None:
                    row["val_goal_maxerr_rad"] = tr.validate_goal()
                else:
                    row.update(tr.validate_motion())
                row["wall_s"] = time.time() - t0
            rows.append(row)
            print("train: " + " ".join(f"{k}={v:.5g}" if isinstance(v, float) else f"{k}={v}"
                                       for k, v in row.items()), flush=True)
            ck = cfg["train"].get("checkpoint_every")
            if ck and (it + 1) % ck == 0 and it != steps - 1:
                # Intermediate export (same files as the end of the run), so that a run cut
                # short still leaves a usable head; overwritten by the final export.
                export_outputs(tr, stats, args.out, cfg)
    t_train = time.time() - t0 - t_data

    export_outputs(tr, stats, args.out, cfg)
    if spec is not None:
        write_scene(spec, cfg, args.out)
    with open(os.path.join(args.out, "train_config.json"), "w") as f:
        json.dump(cfg, f, indent=1)
    keys = sorted({k for r in rows for k in r} - {"step"})
    with open(os.path.join(args.out, "loss_curve.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step"] + keys)
        for r in rows:
            w.writerow([r["step"]] + [f"{r[k]:.6g}" if k in r else "" for k in keys])
    plot_curve(rows, os.path.join(args.out, "loss_curve.png"),
               f"{os.path.basename(os.path.normpath(args.out))}: {cfg['train']['objective']}")
    if spec is not None:
        from make_check import make_check  # C++ parity requests (tests/unit/policy/head)
        make_check(args.out, cfg)
    else:
        from make_check import make_check_mujoco
        make_check_mujoco(args.out, cfg, val)
    print(f"train: wrote {args.out}; data {t_data:.1f} s, training {t_train:.1f} s, "
          f"total {time.time() - t0:.1f} s", flush=True)


def write_scene(spec, cfg, out):
    scene = {"goals": spec.goals.tolist(), "goal_tolerance": spec.goal_tolerance,
             "goal_hold_s": spec.goal_hold_s, "task_id": spec.task_id}
    with open(os.path.join(out, "scene.yaml"), "w") as f:
        f.write("# The scene this head was trained on (policy.builtin.scene); features: "
                f"image_tokens {cfg['features']['image_tokens']}, "
                f"text_tokens {cfg['features']['text_tokens']}.\n")
        yaml.safe_dump(scene, f, default_flow_style=None, sort_keys=False)


if __name__ == "__main__":
    main()
