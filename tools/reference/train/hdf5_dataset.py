"""Demonstrations recorded through driftd (robomimic-style HDF5, tools/record/mcap_to_hdf5.py)
as training samples of the head (`data.source: hdf5`, docs/training.md "MuJoCo").

File layout read here (each missing or malformed key is an error naming it):

  data/demo_N/actions          [T, A]  executed command rows at the action rate
  data/demo_N/obs/joint_pos    [T, A]  measured joint positions (the head's state)
  data/demo_N/obs/cube_pose    [T, 7]  cube position xyz + quaternion wxyz (the observation;
                                       a NaN row: no truth sample for that step)
  data/demo_N attrs            success (bool), seed

One sample per action step k (with a cube pose) of every successful demo: tokens of cube_pose[k] (the `mujoco`
feature source, tools/reference/train/mujoco_features.py), state joint_pos[k], label chunk
actions[k .. k+H-1] (rows past the end hold the last action). The split into training and
held-out demos is by demo and independent of the training seed, so every head of a
comparison is validated on the same demos.
"""
import os
import re
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import normalizer_reference as nref  # noqa: E402


class DemoFileError(ValueError):
    """A demonstration file that does not have the layout above (message names the key)."""


def _demo_index(name):
    m = re.fullmatch(r"demo_(\d+)", name)
    return int(m.group(1)) if m else None


def _dataset(f, key, ndim, cols=None, allow_nan=False):
    if key not in f:
        raise DemoFileError(f"{f.filename}: missing key '{key}'")
    d = f[key]
    if not hasattr(d, "shape"):
        raise DemoFileError(f"{f.filename}: '{key}' is a group, want a dataset")
    a = np.asarray(d[()], dtype=np.float64)
    if a.ndim != ndim or (cols is not None and a.shape[-1] != cols):
        want = f"[T, {cols}]" if cols is not None else f"{ndim} dimensions"
        raise DemoFileError(f"{f.filename}: '{key}' has shape {list(a.shape)}, want {want}")
    bad = ~np.isfinite(a)
    if allow_nan:
        bad &= ~np.isnan(a)
    if bad.any():
        raise DemoFileError(f"{f.filename}: '{key}' holds non-finite values")
    return a


def read_demos(path, action_dim, only_successful=True):
    """Reads every demo of the file: a list of dicts (name, seed, success, actions [T, A],
    joint_pos [T, A], cube_pose [T, 7]) in demo-number order; with only_successful the
    failed ones are dropped. Raises DemoFileError on a malformed file."""
    import h5py
    if not os.path.exists(path):
        raise DemoFileError(f"{path}: no such file")
    demos = []
    with h5py.File(path, "r") as f:
        if "data" not in f:
            raise DemoFileError(f"{path}: missing key 'data'")
        names = [n for n in f["data"].keys() if _demo_index(n) is not None]
        if not names:
            raise DemoFileError(f"{path}: 'data' holds no demo_N group")
        for n in sorted(names, key=_demo_index):
            base = f"data/{n}"
            if "success" not in f[base].attrs:
                raise DemoFileError(f"{path}: missing attribute '{base}.attrs[success]'")
            ok = bool(f[base].attrs["success"])
            act = _dataset(f, f"{base}/actions", 2, action_dim)
            q = _dataset(f, f"{base}/obs/joint_pos", 2, action_dim)
            # NaN rows: steps the recording has no truth sample for (not used as samples).
            pose = _dataset(f, f"{base}/obs/cube_pose", 2, 7, allow_nan=True)
            if not (act.shape[0] == q.shape[0] == pose.shape[0]) or act.shape[0] == 0:
                raise DemoFileError(
                    f"{path}: '{base}': actions, obs/joint_pos and obs/cube_pose have "
                    f"{act.shape[0]}, {q.shape[0]}, {pose.shape[0]} rows (want equal, > 0)")
            seed = f[base].attrs.get("seed", -1)
            demos.append({"name": n, "seed": int(np.asarray(seed).reshape(-1)[0]),
                          "success": ok, "actions": act, "joint_pos": q, "cube_pose": pose})
    if only_successful:
        demos = [d for d in demos if d["success"]]
        if not demos:
            raise DemoFileError(f"{path}: no demo has attrs success = true")
    return demos


def split_demos(demos, val_fraction, split_seed=0):
    """(train, val) by demo: a seeded permutation, at least one held-out demo."""
    n = len(demos)
    n_val = max(1, int(round(val_fraction * n))) if n > 1 else 0
    perm = np.random.default_rng(split_seed).permutation(n)
    val_ids = set(perm[:n_val].tolist())
    train = [d for i, d in enumerate(demos) if i not in val_ids]
    val = [d for i, d in enumerate(demos) if i in val_ids]
    return train, val


def chunk_rows(T, H):
    """Row indices of the label chunks of a T-step demo: [T, H], row k+h clamped to T-1."""
    return np.minimum(np.arange(T)[:, None] + np.arange(H)[None, :], T - 1)


def compute_stats(demos, name="arm"):
    """min_max of the training states and actions, one group of all coordinates each."""
    def group(x):
        return {"name": name, "mode": "min_max",
                "min": [float(v) for v in x.min(axis=0)],
                "max": [float(v) for v in x.max(axis=0)]}
    q = np.concatenate([d["joint_pos"] for d in demos])
    a = np.concatenate([d["actions"] for d in demos])
    return {"state": [group(q)], "action": [group(a)]}


def mujoco_token_fn(vl_dim, image_tokens=4, text_tokens=2):
    """The `mujoco` feature source's tokens of one obs/cube_pose row [x y z qw qx qy qz]
    (docs/mujoco_features.md), memoized on the quantized observation vector: the cube rests
    for most of a demo, so most rows share their tokens."""
    import mujoco_features as mf
    cache = {}

    def tokens(pose):
        o = mf.mujoco_obs(pose[:3], pose[3:7])
        key = o.tobytes()
        if key not in cache:
            cache[key] = mf.encode_obs(o, vl_dim, 0, image_tokens, text_tokens)
        return cache[key]
    tokens.obs = lambda pose: mf.mujoco_obs(pose[:3], pose[3:7])
    return tokens


class HDF5Dataset:
    """All samples of a set of demos as torch tensors (the interface of dataset.DemoDataset:
    batch(idx) -> vl, is_image, tok_valid, state, chunk, valid; n; step).

    tokens(pose) -> (tok [S, D] float32, is_image [S], valid [S]) encodes one cube pose
    (mujoco_token_fn).
    The label chunks are gathered per batch from the normalized action rows (no [N, H, A]
    copy); the tokens are computed once per sample."""

    def __init__(self, demos, stats, tokens, horizon, max_state_dim, max_action_dim):
        H = horizon
        J = demos[0]["actions"].shape[1]
        self.H, self.J = H, J
        toks, rows, states, acts, steps, eps, poses = [], [], [], [], [], [], []
        offset = 0
        first = None
        has_pose = []
        for e, d in enumerate(demos):
            T = d["actions"].shape[0]
            ok = np.all(np.isfinite(d["cube_pose"]), axis=1)
            has_pose.append(ok)
            for k in np.nonzero(ok)[0]:
                first = tokens(d["cube_pose"][k])
                toks.append(first[0])
            poses.append(d["cube_pose"])
            rows.append(chunk_rows(T, H) + offset)
            states.append(d["joint_pos"])
            acts.append(d["actions"])
            steps.append(np.arange(T))
            eps.append(np.full(T, e))
            offset += T
        self.is_image = torch.from_numpy(np.asarray(first[1], dtype=bool))
        self.tok_valid = torch.from_numpy(np.asarray(first[2], dtype=bool))
        if first is None:
            raise DemoFileError("no step of the selected demos has a cube pose")
        # Samples: the steps with a pose; their label chunks index all action rows.
        sel = torch.from_numpy(np.nonzero(np.concatenate(has_pose))[0]).long()
        self.vl = torch.from_numpy(np.stack(toks).astype(np.float32))
        self.rows = torch.from_numpy(np.concatenate(rows)).long()[sel]
        s = nref.normalize(stats["state"], np.concatenate(states)[sel.numpy()])
        a = nref.normalize(stats["action"], np.concatenate(acts))
        self.state = torch.zeros(sel.shape[0], max_state_dim)
        self.state[:, :J] = torch.from_numpy(s)
        self.actions = torch.zeros(offset, max_action_dim)
        self.actions[:, :J] = torch.from_numpy(a)
        self.valid = torch.zeros(H, max_action_dim)
        self.valid[:, :J] = 1.0
        self.step = torch.from_numpy(np.concatenate(steps)).long()[sel]
        self.episode = torch.from_numpy(np.concatenate(eps)).long()[sel]
        self.n = int(sel.shape[0])
        self.n_missing_pose = offset - self.n
        # Raw poses and their observation vectors, for check.json (make_check_mujoco).
        self.cube_pose = np.concatenate(poses)[sel.numpy()]
        self.obs = np.stack([tokens.obs(p) for p in self.cube_pose]) \
            if hasattr(tokens, "obs") else None
        self.n_demos = len(demos)

    def batch(self, idx):
        B = idx.shape[0]
        return {"vl": self.vl[idx], "is_image": self.is_image.expand(B, -1),
                "tok_valid": self.tok_valid.expand(B, -1), "state": self.state[idx],
                "chunk": self.actions[self.rows[idx]], "valid": self.valid.expand(B, -1, -1)}
