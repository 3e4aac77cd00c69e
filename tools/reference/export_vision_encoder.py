"""Exporter: a VisionEncoder (tools/reference/vision_encoder.py) -> safetensors for the C++
built-in encoder (vision/encoder/). The config, vocabulary and mean/std travel in
__metadata__ as {"format": "drift-vision-encoder-v1", "config": "<JSON>"}.

Usage as a tool (after training your own encoder with the same module):
    /usr/bin/python3 tools/reference/export_vision_encoder.py --checkpoint ckpt.pt \
        --config config.json --out encoder.safetensors [--dtype F32|BF16|F16]
where ckpt.pt holds a VisionEncoder state_dict and config.json the EncoderConfig fields
(including "vocab", "mean", "std").
"""
import argparse
import json

import torch

from export_safetensors import round_like_export, write_safetensors
from vision_encoder import EncoderConfig, VisionEncoder


def export_encoder(model, path, dtype="F32"):
    model.c.validate()
    write_safetensors(path, dict(model.state_dict()), model.c.metadata(), dtype)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--dtype", default="F32", choices=["F32", "BF16", "F16"])
    args = ap.parse_args()
    with open(args.config) as f:
        cfg = EncoderConfig(**json.load(f))
    model = VisionEncoder(cfg)
    model.load_state_dict(torch.load(args.checkpoint, map_location="cpu"))
    round_like_export(model, args.dtype)
    export_encoder(model, args.out, args.dtype)


if __name__ == "__main__":
    main()
