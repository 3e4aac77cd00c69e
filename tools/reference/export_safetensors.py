"""Exporter: a DrifOv state_dict -> safetensors, with the model config in __metadata__.

The safetensors layout is written here directly (8-byte little-endian header length, JSON
header, raw little-endian tensor bytes) so no extra Python package is needed.

Usage as a tool:
    /usr/bin/python3 tools/reference/export_safetensors.py --checkpoint ckpt.pt \
        --config config.json --out head.safetensors [--dtype F32|BF16|F16]
where ckpt.pt holds a DrifOvHead state_dict and config.json the DrifOvConfig fields.
"""
import argparse
import json
import struct

import numpy as np
import torch

_TORCH_DTYPES = {"F32": torch.float32, "BF16": torch.bfloat16, "F16": torch.float16}


def tensor_bytes(t: torch.Tensor, dtype: str) -> bytes:
    t = t.detach().to(torch.float32).contiguous()
    if dtype == "F32":
        return t.numpy().astype("<f4").tobytes()
    if dtype == "F16":
        return t.numpy().astype("<f2").tobytes()
    if dtype == "BF16":
        # Round to nearest even in torch, then reinterpret the 16-bit pattern.
        return t.to(torch.bfloat16).view(torch.int16).numpy().astype("<i2").tobytes()
    raise ValueError(f"unsupported dtype {dtype}")


def write_safetensors(path, tensors, metadata=None, dtype="F32"):
    """tensors: name -> torch.Tensor (or (tensor, dtype) to override the dtype per tensor)."""
    header = {}
    blobs = []
    offset = 0
    for name in sorted(tensors):
        value = tensors[name]
        t, dt = value if isinstance(value, tuple) else (value, dtype)
        blob = tensor_bytes(t, dt)
        header[name] = {"dtype": dt, "shape": list(t.shape),
                        "data_offsets": [offset, offset + len(blob)]}
        blobs.append(blob)
        offset += len(blob)
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in metadata.items()}
    raw = json.dumps(header, separators=(",", ":")).encode("utf-8")
    raw += b" " * ((8 - len(raw) % 8) % 8)  # keep tensor data 8-byte aligned
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(raw)))
        f.write(raw)
        for blob in blobs:
            f.write(blob)


def export_head(model, path, dtype="F32"):
    write_safetensors(path, dict(model.state_dict()), model.c.metadata(), dtype)


def round_like_export(model, dtype):
    """Round the model's parameters in place to what a `dtype` export stores, so the
    reference computes with exactly the weights the C++ head will load."""
    if dtype == "F32":
        return
    with torch.no_grad():
        for p in model.parameters():
            p.copy_(p.to(_TORCH_DTYPES[dtype]).to(torch.float32))


def main():
    from drifov_reference import DrifOvConfig, DrifOvHead
    ap = argparse.ArgumentParser()
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--config", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--dtype", default="F32", choices=sorted(_TORCH_DTYPES))
    args = ap.parse_args()
    with open(args.config) as f:
        cfg = DrifOvConfig(**json.load(f))
    model = DrifOvHead(cfg)
    model.load_state_dict(torch.load(args.checkpoint, map_location="cpu"))
    export_head(model, args.out, args.dtype)


if __name__ == "__main__":
    main()
