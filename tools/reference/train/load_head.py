"""Reads an exported head (safetensors written by export_safetensors.export_head) back into
the PyTorch reference module, so that evaluations run exactly the shipped file."""
import json
import struct
from dataclasses import fields

import numpy as np
import torch

from drifov_reference import DrifOvConfig, DrifOvHead

_NP = {"F32": "<f4", "F16": "<f2"}


def read_safetensors(path):
    """Returns (tensors: name -> float32 torch tensor, metadata: dict)."""
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n).decode("utf-8"))
        data = f.read()
    meta = header.pop("__metadata__", {})
    out = {}
    for name, h in header.items():
        a, b = h["data_offsets"]
        raw = data[a:b]
        if h["dtype"] == "BF16":
            bits = np.frombuffer(raw, "<u2").astype(np.uint32) << 16
            arr = bits.view(np.float32)
        else:
            arr = np.frombuffer(raw, _NP[h["dtype"]]).astype(np.float32)
        out[name] = torch.from_numpy(arr.reshape(h["shape"]).copy())
    return out, meta


def config_from_metadata(meta):
    kw = {}
    for f in fields(DrifOvConfig):
        if f.name not in meta:
            continue
        v = meta[f.name]
        kw[f.name] = (v == "1") if f.type in (bool, "bool") else \
            (float(v) if f.type in (float, "float") else int(v))
    return DrifOvConfig(**kw)


def load_head(path):
    tensors, meta = read_safetensors(path)
    model = DrifOvHead(config_from_metadata(meta))
    model.load_state_dict(tensors)
    model.eval()
    return model
