"""Golden generator for the C++ parity tests (run by CMake during the build).

Writes into --out:
  head_f32.safetensors, head_bf16.safetensors, head_uncond.safetensors  (small random heads)
  stats.json                                                            (normalizer stats)
  case_<name>.safetensors   inputs in physical units + expected physical output
Every case is computed by the PyTorch reference: normalize -> head -> unnormalize ->
hard prefix copy in physical units.
"""
import argparse
import copy
import json
import math
import os

import numpy as np
import torch

import drifov_reference as ref
import normalizer_reference as nref
from export_safetensors import export_head, round_like_export, write_safetensors

SMALL = dict(n_blocks=2, d_model=64, n_heads=4, ffn_dim=256, horizon=10, max_state_dim=20,
             max_action_dim=20, vl_dim=48, n_embodiments=3, state_hidden=32,
             decoder_hidden=48)
EMBODIMENT = 1

STATS = {
    "state": [
        {"name": "arm", "mode": "min_max", "clip": 1.0,
         "min": [-1.0, -2.0, -0.5, -3.0, -1.0, -1.5, -2.5], "max": [1.0, 2.0, 1.5, 3.0, 0.5, 1.5, 0.5]},
        {"name": "gripper", "mode": "mean_std",
         "mean": [0.02, 0.5], "std": [0.01, 0.0]},
    ],
    "action": [
        {"name": "arm", "mode": "percentile", "clip": 1.0,
         "q01": [-0.8, -1.5, -0.4, -2.0, -0.9, -1.0, -2.0], "q99": [0.9, 1.6, 1.2, 2.5, 0.4, 1.2, 0.4]},
        {"name": "gripper", "mode": "min_max", "min": [0.3], "max": [0.3]},
        {"name": "base", "mode": "mean_std", "mean": [0.1, -0.2, 0.0, 0.3],
         "std": [0.5, 0.25, 1.0, 0.75]},
    ],
}


def randomize(model, gen):
    """Random weights with O(1) activations; LayerNorm affine parameters are random too so
    the test catches a missing or mis-ordered gamma/beta."""
    with torch.no_grad():
        for mod in model.modules():
            if isinstance(mod, torch.nn.LayerNorm):
                mod.weight.copy_(1 + 0.2 * torch.randn(mod.weight.shape, generator=gen))
                mod.bias.copy_(0.2 * torch.randn(mod.bias.shape, generator=gen))
            elif isinstance(mod, torch.nn.Linear):
                mod.weight.copy_(torch.randn(mod.weight.shape, generator=gen) / math.sqrt(mod.in_features))
                mod.bias.copy_(0.2 * torch.randn(mod.bias.shape, generator=gen))
            elif isinstance(mod, torch.nn.Embedding):
                mod.weight.copy_(0.5 * torch.randn(mod.weight.shape, generator=gen))
            elif isinstance(mod, ref.EmbodimentLinear):
                mod.w.copy_(torch.randn(mod.w.shape, generator=gen) / math.sqrt(mod.w.shape[1]))
                mod.b.copy_(0.2 * torch.randn(mod.b.shape, generator=gen))


def round_linear_weights_bf16(model):
    """What the C++ head computes with when it loads an F32 file with `dtype: bf16`: the
    weight matrices of the linear layers rounded to bf16 (nearest, ties to even); biases,
    LayerNorm and embeddings stay float32."""
    with torch.no_grad():
        for mod in model.modules():
            w = mod.weight if isinstance(mod, torch.nn.Linear) else (
                mod.w if isinstance(mod, ref.EmbodimentLinear) else None)
            if w is not None:
                w.copy_(w.to(torch.bfloat16).to(torch.float32))
    return model


def dims(groups):
    return sum(len(g.get("min", g.get("q01", g.get("mean")))) for g in groups)


def run_case(model, inp):
    """Physical-unit request -> physical chunk, the way the C++ head must compute it."""
    c = model.c
    H, A = c.horizon, c.max_action_dim
    sd, ad = dims(STATS["state"]), dims(STATS["action"])
    L = inp["L"]
    state_n = np.zeros(c.max_state_dim, np.float32)
    state_n[:sd] = nref.normalize(STATS["state"], inp["state"])
    prefix_n = np.zeros((H, A), np.float32)
    mask = np.zeros((H, A), np.float32)
    if L > 0:
        prefix_n[:L, :ad] = nref.normalize(STATS["action"], inp["prefix"])
        mask[:L, :ad] = inp["prefix_mask"]
    with torch.no_grad():
        a_tilde = model(torch.from_numpy(inp["vl"]), torch.from_numpy(inp["is_image"] > 0),
                        torch.from_numpy(inp["vl_valid"] > 0), torch.from_numpy(state_n),
                        EMBODIMENT, torch.from_numpy(prefix_n), torch.from_numpy(mask), L,
                        inp["offset"]).numpy()
    out = nref.unnormalize(STATS["action"], a_tilde[:, :ad])
    if L > 0:
        m = inp["prefix_mask"] > 0
        out[:L][m] = inp["prefix"][m]  # hard prefix copy, physical units
    return out.astype(np.float32)


def make_inputs(rng, c, L, offset, coord_mask):
    H = c.horizon
    sd, ad = dims(STATS["state"]), dims(STATS["action"])
    S = 12
    is_image = np.array([1] * 7 + [0] * 5, np.float32)
    vl_valid = np.ones(S, np.float32)
    vl_valid[[3, 10]] = 0
    inp = {
        "vl": rng.standard_normal((S, c.vl_dim)).astype(np.float32),
        "is_image": is_image, "vl_valid": vl_valid,
        "state": rng.uniform(-1.5, 1.5, sd).astype(np.float32),
        "prefix": rng.uniform(-1.0, 1.0, (L, ad)).astype(np.float32),
        "prefix_mask": np.ones((L, ad), np.float32), "L": L, "offset": offset,
    }
    if coord_mask and L > 0:
        inp["prefix_mask"][:, 7] = 0  # gripper not committed
        inp["prefix_mask"][L - 1, 8:] = 0  # last committed row without the base
    assert H > L
    return inp


def save_case(path, inp, expected, model_file):
    tensors = {k: torch.from_numpy(np.asarray(inp[k], np.float32))
               for k in ("vl", "is_image", "vl_valid", "state", "prefix", "prefix_mask")}
    tensors["expected"] = torch.from_numpy(expected)
    write_safetensors(path, tensors, {"L": inp["L"], "offset": inp["offset"],
                                      "embodiment": EMBODIMENT, "model": model_file})


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    torch.manual_seed(0)
    rng = np.random.default_rng(1234)
    with open(os.path.join(args.out, "stats.json"), "w") as f:
        json.dump(STATS, f, indent=1)

    models = {}
    for name, cond, dtype, seed in (("head_f32", True, "F32", 1), ("head_bf16", True, "BF16", 2),
                                    ("head_uncond", False, "F32", 3)):
        cfg = ref.DrifOvConfig(**SMALL, prefix_conditioning=cond)
        model = ref.DrifOvHead(cfg).eval()
        randomize(model, torch.Generator().manual_seed(seed))
        export_head(model, os.path.join(args.out, name + ".safetensors"), dtype)
        round_like_export(model, dtype)  # the reference now holds exactly the stored weights
        models[name] = model
    models["head_f32@bf16"] = round_linear_weights_bf16(copy.deepcopy(models["head_f32"]))

    H = SMALL["horizon"]
    cases = [
        ("no_prefix", "head_f32", 0, 0, False),
        ("partial_prefix", "head_f32", 4, 2, True),
        ("full_prefix", "head_f32", H - 1, H - 1, False),
        ("offset_zero", "head_f32", 6, 0, True),
        ("uncond", "head_uncond", 0, 0, False),
        ("uncond_prefix", "head_uncond", 3, 1, True),
        ("bf16_no_prefix", "head_bf16", 0, 0, False),
        ("bf16_partial_prefix", "head_bf16", 5, 3, True),
        # head_f32.safetensors loaded with dtype bf16 (rounded at load).
        ("f32_file_as_bf16", "head_f32@bf16", 4, 2, True),
    ]
    for case, model_name, L, offset, coord_mask in cases:
        inp = make_inputs(rng, models[model_name].c, L, offset, coord_mask)
        expected = run_case(models[model_name], inp)
        save_case(os.path.join(args.out, f"case_{case}.safetensors"), inp, expected,
                  model_name.split("@")[0] + ".safetensors")
    with open(os.path.join(args.out, "cases.txt"), "w") as f:
        f.write("\n".join(c[0] for c in cases) + "\n")


if __name__ == "__main__":
    main()
