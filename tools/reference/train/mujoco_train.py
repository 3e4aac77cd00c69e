"""The MuJoCo pick-and-place side of the trainer (`data.source: hdf5`, docs/training.md
"MuJoCo"): the data set of demonstrations recorded through driftd, and the held-out checks
that matter for the robot — chunk error in joint units and the chunks' finite-difference
velocity / acceleration against the safety filter's limits."""
import os
import sys

import numpy as np
import torch
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))
import batched_head as bh  # noqa: E402
import hdf5_dataset as hd  # noqa: E402
import normalizer_reference as nref  # noqa: E402


def build_hdf5(cfg, repo):
    """(train, val, stats) from cfg["data"]: path (relative to the repository or absolute),
    val_fraction (default 0.1), split_seed (default 0), only_successful (default true)."""
    dc, mc, fc = cfg["data"], cfg["model"], cfg["features"]
    if cfg["train"].get("overlap", {}).get("model_prefix_prob", 0.0) > 0.0:
        # Trainer.model_prefix finds the earlier observation as sample idx - s, which holds
        # within an episode of the simulator's data set only.
        raise ValueError("train.overlap.model_prefix_prob > 0 is not supported with "
                         "data.source: hdf5")
    path = dc["path"]
    if not os.path.isabs(path):
        path = os.path.join(repo, path)
    J = int(mc["max_action_dim"])
    demos = hd.read_demos(path, J, bool(dc.get("only_successful", True)))
    train, val = hd.split_demos(demos, float(dc.get("val_fraction", 0.1)),
                                int(dc.get("split_seed", 0)))
    if not train or not val:
        raise hd.DemoFileError(f"{path}: {len(demos)} usable demos: too few to split "
                               "into training and held-out demos")
    stats = hd.compute_stats(train)
    tokens = hd.mujoco_token_fn(int(mc["vl_dim"]), int(fc["image_tokens"]),
                                int(fc["text_tokens"]))
    mk = lambda d: hd.HDF5Dataset(d, stats, tokens, int(mc["horizon"]),
                                  int(mc["max_state_dim"]), J)
    cfg["data"]["train_demos"] = [d["name"] for d in train]
    cfg["data"]["val_demos"] = [d["name"] for d in val]
    return mk(train), mk(val), stats


def load_motion_limits(robot_config):
    """{"velocity": [J], "accel": [J], "rate_hz"} from a driftd config's robot.joints and
    rates.action_hz (the safety filter's limits, config/mujoco-pick.yaml)."""
    with open(robot_config) as f:
        c = yaml.safe_load(f)
    joints = c["robot"]["joints"]
    return {"velocity": np.array([float(j["velocity_limit"]) for j in joints]),
            "accel": np.array([float(j["acceleration_limit"]) for j in joints]),
            "rate_hz": float(c["rates"]["action_hz"]),
            "names": [j["name"] for j in joints]}


def chunk_motion(chunks, limits):
    """Finite differences between the rows of chunks [N, H, J] (joint units) at the action
    rate, against the limits: max and 99th percentile of |v| / v_max and |a| / a_max over
    all rows and joints, and the fraction of row transitions where any joint exceeds its
    limit (the executor interpolates linearly between rows, so the row-to-row difference is
    the commanded velocity the safety filter sees)."""
    r = limits["rate_hz"]
    v = np.diff(chunks, axis=1) * r / limits["velocity"]
    a = np.diff(chunks, n=2, axis=1) * r * r / limits["accel"]
    av, aa = np.abs(v), np.abs(a)
    return {"v_ratio_max": float(av.max()), "v_ratio_p99": float(np.percentile(av.max(-1), 99)),
            "v_over_frac": float((av.max(-1) > 1.0).mean()),
            "a_ratio_max": float(aa.max()), "a_ratio_p99": float(np.percentile(aa.max(-1), 99)),
            "a_over_frac": float((aa.max(-1) > 1.0).mean())}


def held_out_chunks(model, d, stats, n=512, seed=12345):
    """(predicted, expert) chunks in joint units for n held-out samples, empty prefix."""
    g = torch.Generator().manual_seed(seed)
    idx = torch.randint(0, d.n, (n,), generator=g)
    b = d.batch(idx)
    with torch.no_grad():
        mem = bh.memory_kv(model, b["vl"], b["is_image"], b["tok_valid"])
        zeros = torch.zeros_like(b["chunk"])
        zl = torch.zeros(n, dtype=torch.long)
        y = bh.forward(model, mem, b["state"], zeros, zeros, zl, zl, zeros, torch.zeros(n))
    J = d.J
    H = y.shape[1]
    un = lambda x: nref.unnormalize(stats["action"], x[:, :, :J].numpy().reshape(-1, J)) \
        .reshape(n, H, J).astype(np.float64)
    return un(y), un(b["chunk"])


def validate_motion(model, d, stats, limits, n=512):
    """Held-out numbers logged by the trainer: mean over samples of max |chunk - label| over
    rows for the arm joints (rad) and the gripper (m, last coordinate), the same for the first
    row alone, and chunk_motion of the predicted chunks (keys prefixed val_)."""
    pred, ref = held_out_chunks(model, d, stats, n)
    err = np.abs(pred - ref)
    out = {"val_maxerr_rad": float(err[:, :, :-1].max(axis=(1, 2)).mean()),
           "val_grip_maxerr_m": float(err[:, :, -1].max(axis=1).mean()),
           # The first row: with no prefix the executor moves from where the arm is to it.
           "val_row0_err_rad": float(err[:, 0, :-1].max(axis=1).mean())}
    if limits is not None:
        out.update({"val_" + k: v for k, v in chunk_motion(pred, limits).items()})
    return out
