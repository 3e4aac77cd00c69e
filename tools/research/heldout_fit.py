#!/usr/bin/python3
"""How far the MuJoCo heads are from fitting the demonstrations (docs/training.md "MuJoCo"), on
the trainer's held-out demos and samples (empty prefix, joint units):

- a k-nearest-neighbour regressor on the raw observation the head's tokens encode (normalized
  joint positions and the 5-value cube vector of docs/mujoco_features.md): the mean of the k
  nearest training samples' chunks. No learning, so what it reaches is a bound on how
  predictable the expert's chunk is from what the head sees;
- for each head folder: the mean max |chunk - expert| over rows and arm joints, the first row's,
  the error by row, and how far the chunk moves (|row 39 - row 0|, mean over samples, per arm
  joint) against the expert's.

    /usr/bin/python3 tools/research/heldout_fit.py --heads data/mujoco_heads2/idp-s0 ...
"""
import argparse
import os
import sys

import numpy as np
import torch

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(ROOT, "tools", "reference", "train"))
sys.path.insert(0, os.path.join(ROOT, "tools", "reference"))
import load_head as lh  # noqa: E402
import mujoco_train as mt  # noqa: E402
import normalizer_reference as nref  # noqa: E402
import train as T  # noqa: E402


def knn_chunks(data, val, idx, k):
    """Mean normalized chunk of the k training samples nearest to each held-out sample idx."""
    ft = np.concatenate([data.state.numpy(), data.obs], 1)
    fv = np.concatenate([val.state.numpy()[idx], val.obs[idx]], 1)
    out = []
    for i in range(0, len(idx), 64):
        q = fv[i:i + 64]
        d2 = (q ** 2).sum(1)[:, None] + (ft ** 2).sum(1)[None, :] - 2.0 * q @ ft.T
        nn = np.argpartition(d2, k, axis=1)[:, :k]
        out.append(data.actions[data.rows[torch.from_numpy(nn)]].numpy().mean(1))
    return np.concatenate(out)


def report(name, pred, ref):
    err = np.abs(pred - ref)[:, :, :-1]
    rows = [0, 10, 20, 30, 39]
    print(f"{name}: max|err| arm {err.max(axis=(1, 2)).mean():.3f} rad, row 0 "
          f"{err[:, 0].max(axis=1).mean():.3f}, mean |err| at rows {rows}: "
          + " ".join(f"{err[:, h].mean():.3f}" for h in rows))
    span = lambda c: np.abs(c[:, -1] - c[:, 0])[:, :-1].mean(0)  # noqa: E731
    print("    |row 39 - row 0| per arm joint: chunk " + " ".join(f"{v:.3f}" for v in span(pred))
          + " / expert " + " ".join(f"{v:.3f}" for v in span(ref)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default=os.path.join(ROOT, "tools/reference/train/mujoco.yaml"))
    ap.add_argument("--data", default=None, help="override data.path")
    ap.add_argument("--heads", nargs="*", default=[], help="head folders (head.safetensors)")
    ap.add_argument("-n", type=int, default=512, help="held-out samples (the trainer's 512)")
    ap.add_argument("-k", type=int, default=8)
    a = ap.parse_args()
    torch.set_num_threads(1)
    cfg = T.load_config(a.config)
    data, val, stats, _ = T.build_data(cfg, a.data)
    J = val.J
    un = lambda x: nref.unnormalize(stats["action"], x[:, :, :J].reshape(-1, J)) \
        .reshape(x.shape[0], x.shape[1], J)  # noqa: E731
    # The same samples as the trainer's held-out checks (mujoco_train.held_out_chunks).
    idx = torch.randint(0, val.n, (a.n,), generator=torch.Generator().manual_seed(12345))
    ref = un(val.actions[val.rows[idx]].numpy())
    report(f"{a.k}-NN on (state, cube vector)", un(knn_chunks(data, val, idx.numpy(), a.k)), ref)
    for d in a.heads:
        model = lh.load_head(os.path.join(d, "head.safetensors"))
        model.eval()
        pred, ref_h = mt.held_out_chunks(model, val, stats, a.n)
        report(d, pred, ref_h)


if __name__ == "__main__":
    main()
