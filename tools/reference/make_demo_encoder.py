"""The demo built-in vision encoder and the goldens of its C++ parity tests.

The encoder is RANDOMLY INITIALISED (fixed seed): we have no vision training data, so it is
a fixed random feature extractor, good for CPU-only deployment tests and CI, not a trained
perception model. Everything is deterministic: re-running writes identical weight bytes.

    /usr/bin/python3 tools/reference/make_demo_encoder.py            # rewrite the committed files
    /usr/bin/python3 tools/reference/make_demo_encoder.py --check    # regenerate into a temp dir
                                                                     # and compare with them
Writes
  models/vision-demo/encoder.safetensors                    224x224, the issue-8 default sizes
  tools/reference/goldens/vision_encoder/
    small_k2.safetensors, small_k3_bf16.safetensors, small_all.safetensors   (tiny models)
    case_<name>.safetensors     expected tokens/is_image/valid (+ text ids) of one input
    tokenizer_cases.json        instruction -> ids with the demo vocabulary
Golden images are not stored: they are hash_image() (an integer hash, reproduced bit for bit
by the C++ test) through preprocess().
"""
import argparse
import filecmp
import json
import math
import os
import sys
import tempfile

import numpy as np
import torch

import vision_encoder as ve
from export_safetensors import round_like_export, write_safetensors
from export_vision_encoder import export_encoder
from tolerance import close_scaled

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
# Cross-CPU tolerance of the committed case outputs (see check()).
GOLDEN_RTOL = 1e-5
GOLDEN_REDUCTION = 3 * 16 * 16

DEMO_VOCAB = [ve.PAD, ve.UNK] + """
a an the to of on in at and then
pick place put move push pull lift drop grasp release open close reach go stop hold
wave point turn rotate slide stack
cube block ball box cup bowl bottle object target drawer door lid gripper arm hand
left right up down forward back home center top bottom
red green blue yellow black white small large
""".split()

SMALL = dict(image_size=32, patch=8, d_model=32, n_blocks=2, n_heads=4, ffn_dim=64,
             vl_dim=16, max_text_tokens=5, max_cameras=3, mean=[0.5, 0.4, 0.3],
             std=[0.25, 0.2, 0.3], vocab=[ve.PAD, ve.UNK, "pick", "the", "red", "cube", "up"])

TOKENIZER_TEXTS = [
    "", "   ", "pick up the red cube", "Pick UP the Red Cube!", "pick,the;red:cube",
    "grab the purple widget", "move to the left then stop and wave at the blue cup",
    "place cube2 on box", "  leading and trailing  ", "open\tthe\ndrawer", "café au lait",
    "don't drop it", "RED-cube_block", "a a a a a a a a a a", "12 cubes",
]


def randomize(model, gen, ln_random):
    """Random weights with O(1) activations. ln_random: random LayerNorm affine parameters
    (the goldens' tiny models, to catch a missing or swapped gamma/beta)."""
    with torch.no_grad():
        for mod in model.modules():
            if isinstance(mod, torch.nn.LayerNorm):
                if ln_random:
                    mod.weight.copy_(1 + 0.2 * torch.randn(mod.weight.shape, generator=gen))
                    mod.bias.copy_(0.2 * torch.randn(mod.bias.shape, generator=gen))
                else:
                    mod.weight.fill_(1.0)
                    mod.bias.zero_()
            elif isinstance(mod, torch.nn.Linear):
                mod.weight.copy_(torch.randn(mod.weight.shape, generator=gen) / math.sqrt(mod.in_features))
                mod.bias.copy_(0.02 * torch.randn(mod.bias.shape, generator=gen))
            elif isinstance(mod, torch.nn.Embedding):
                mod.weight.copy_(0.5 * torch.randn(mod.weight.shape, generator=gen))


def build(cfg, seed, ln_random):
    model = ve.VisionEncoder(cfg).eval()
    randomize(model, torch.Generator().manual_seed(seed), ln_random)
    return model


def golden_images(cfg, n_cam, seed):
    return torch.stack([ve.preprocess(ve.hash_image(c, cfg.image_size, seed), cfg.mean, cfg.std)
                        for c in range(n_cam)])


def write_case(path, model, model_file, n_cam, seed, instruction):
    cfg = model.c
    ids = ve.tokenize(instruction, cfg.vocab, cfg.max_text_tokens)
    with torch.no_grad():
        tokens, is_image, valid = model(golden_images(cfg, n_cam, seed), ids)
    tensors = {
        "tokens": tokens,
        "is_image": is_image.to(torch.float32),
        "valid": valid.to(torch.float32),
        # safetensors of the head's reader holds floats only; ids are small integers.
        "text_ids": torch.tensor(ids if ids else [0], dtype=torch.float32),
    }
    md = {"model": model_file, "cameras": n_cam, "seed": seed, "instruction": instruction,
          "n_text": len(ids)}
    write_safetensors(path, tensors, md)


def generate(model_dir, gold_dir):
    os.makedirs(model_dir, exist_ok=True)
    os.makedirs(gold_dir, exist_ok=True)
    torch.set_num_threads(1)

    demo = build(ve.EncoderConfig(vocab=DEMO_VOCAB), seed=8, ln_random=False)
    export_encoder(demo, os.path.join(model_dir, "encoder.safetensors"))

    smalls = {
        "small_k2": (ve.EncoderConfig(image_tokens=4, **SMALL), "F32", 11),
        "small_k3_bf16": (ve.EncoderConfig(image_tokens=9, **SMALL), "BF16", 12),
        "small_all": (ve.EncoderConfig(image_tokens=16, **SMALL), "F32", 13),
    }
    models = {}
    for name, (cfg, dtype, seed) in smalls.items():
        m = build(cfg, seed, ln_random=True)
        round_like_export(m, dtype)  # the reference computes with the stored weights
        export_encoder(m, os.path.join(gold_dir, name + ".safetensors"), dtype)
        models[name] = m

    cases = [
        ("small_k2_1cam", "small_k2", 1, 1, "pick up the red cube"),
        ("small_k2_3cam", "small_k2", 3, 2, "Pick the RED thing up, quickly!"),
        ("small_k2_notext", "small_k2", 2, 3, ""),
        ("small_k3_bf16_2cam", "small_k3_bf16", 2, 4, "the cube"),
        ("small_all_2cam", "small_all", 2, 5, "up up up up up up up"),
    ]
    for case, mname, n_cam, seed, text in cases:
        write_case(os.path.join(gold_dir, f"case_{case}.safetensors"), models[mname],
                   f"tools/reference/goldens/vision_encoder/{mname}.safetensors", n_cam, seed, text)
    for n_cam in (1, 2):
        write_case(os.path.join(gold_dir, f"case_demo_{n_cam}cam.safetensors"), demo,
                   "models/vision-demo/encoder.safetensors", n_cam, 20 + n_cam,
                   "pick up the red cube and place it in the bowl")

    tok = [{"text": t, "ids": ve.tokenize(t, DEMO_VOCAB, 8)} for t in TOKENIZER_TEXTS]
    with open(os.path.join(gold_dir, "tokenizer_cases.json"), "w") as f:
        json.dump({"max_text_tokens": 8, "vocab": DEMO_VOCAB, "cases": tok}, f, indent=1,
                  ensure_ascii=False)
        f.write("\n")


def read_st(path):
    import struct
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
        data = f.read()
    out = {}
    for k, v in header.items():
        if k == "__metadata__":
            continue
        b, e = v["data_offsets"]
        if v["dtype"] == "F32":
            out[k] = np.frombuffer(data[b:e], dtype="<f4").reshape(v["shape"])
    return header.get("__metadata__", {}), out


def check(model_dir, gold_dir):
    """Weights and inputs must be byte-identical; reference outputs are float32 torch results
    whose rounding differs across CPUs (Intel vs AMD kernels, SIMD width), so the tensors of a
    case are compared scaled to their values (tolerance.py): rtol 1e-5 of max|ref| (~84 eps;
    torch-vs-torch differences are a few eps) plus eps * 768, the demo encoder's longest dot
    product (patch embedding 3 * 16 * 16). A changed input, weight or op moves tokens by
    more than 1e-3 of their scale and still fails."""
    ok = True
    with tempfile.TemporaryDirectory() as tmp:
        tm, tg = os.path.join(tmp, "model"), os.path.join(tmp, "gold")
        generate(tm, tg)
        pairs = [(os.path.join(tm, "encoder.safetensors"), os.path.join(model_dir, "encoder.safetensors"))]
        pairs += [(os.path.join(tg, n), os.path.join(gold_dir, n)) for n in sorted(os.listdir(tg))]
        for new, old in pairs:
            name = os.path.basename(old)
            if not os.path.exists(old):
                print(f"missing committed file {old}")
                ok = False
            elif filecmp.cmp(new, old, shallow=False):
                continue
            elif name.startswith("case_"):
                mn, tn = read_st(new)
                mo, to = read_st(old)
                same = mn == mo and tn.keys() == to.keys()
                for k in sorted(tn) if same else []:
                    good, err, bound = close_scaled(tn[k], to[k], GOLDEN_RTOL, GOLDEN_REDUCTION)
                    if not good:
                        print(f"{old}: {k} differs from the regenerated file by {err:.3g} "
                              f"(> {GOLDEN_RTOL} * max|ref| + eps * {GOLDEN_REDUCTION} = {bound:.3g})")
                        same = False
                if not same:
                    print(f"{old} differs from the regenerated file")
                    ok = False
            else:
                print(f"{old} is not byte-identical to the regenerated file")
                ok = False
    print("reproducible" if ok else "NOT reproducible")
    return ok


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model-dir", default=os.path.join(REPO, "models", "vision-demo"))
    ap.add_argument("--gold-dir", default=os.path.join(HERE, "goldens", "vision_encoder"))
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    if args.check:
        sys.exit(0 if check(args.model_dir, args.gold_dir) else 1)
    generate(args.model_dir, args.gold_dir)


if __name__ == "__main__":
    main()
