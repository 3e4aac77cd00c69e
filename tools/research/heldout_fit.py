#!/usr/bin/python3
"""How far the MuJoCo heads are from fitting the demonstrations (docs/training.md "MuJoCo"), on
the trainer's held-out demos and samples (empty prefix, joint units):

- a k-nearest-neighbour regressor on the raw observation the head's tokens encode (normalized
  joint positions and the 5-value cube vector of docs/mujoco_features.md): the mean of the k
  nearest training samples' chunks. No learning, so what it reaches is a bound on how
  predictable the expert's chunk is from what the head sees;
- with --mlp STEPS: a two-layer MLP (256 GELU units each, 142 k parameters, about the head's
  138 k) trained with AdamW (lr 2e-3, batch 32, plain MSE on the whole chunk) on the
  normalized state and either the raw cube vector (`raw`) or the head's 4 image tokens
  flattened (`tokens`): what a network of the head's size reaches on the same inputs;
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


def mlp_chunks(data, val, idx, steps, inputs):
    """Held-out chunks (normalized) of the --mlp baseline after `steps` steps."""
    J, H = val.J, val.H
    if inputs == "raw":
        x_of = lambda d, i: torch.cat([d.state[i], torch.from_numpy(d.obs[i.numpy()]).float()], 1)  # noqa: E731,E501
    else:
        x_of = lambda d, i: torch.cat([d.state[i], d.vl[i][:, :4].flatten(1)], 1)  # noqa: E731
    torch.manual_seed(0)
    n_in = x_of(data, torch.arange(1)).shape[1]
    net = torch.nn.Sequential(torch.nn.Linear(n_in, 256), torch.nn.GELU(),
                              torch.nn.Linear(256, 256), torch.nn.GELU(),
                              torch.nn.Linear(256, H * J))
    opt = torch.optim.AdamW(net.parameters(), lr=2e-3)
    g = torch.Generator().manual_seed(0)
    for _ in range(steps):
        i = torch.randint(0, data.n, (32,), generator=g)
        y = net(x_of(data, i)).view(-1, H, J)
        loss = ((y - data.actions[data.rows[i]][:, :, :J]) ** 2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    with torch.no_grad():
        return net(x_of(val, idx)).view(-1, H, J).numpy()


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
    ap.add_argument("--mlp", type=int, default=0, help="train the MLP baseline this many steps")
    ap.add_argument("--mlp-inputs", default="raw,tokens")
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
    if a.mlp > 0:
        for inputs in a.mlp_inputs.split(","):
            report(f"MLP on (state, {inputs}), {a.mlp} steps",
                   un(mlp_chunks(data, val, idx, a.mlp, inputs)), ref)
    for d in a.heads:
        model = lh.load_head(os.path.join(d, "head.safetensors"))
        model.eval()
        pred, ref_h = mt.held_out_chunks(model, val, stats, a.n)
        report(d, pred, ref_h)


if __name__ == "__main__":
    main()
