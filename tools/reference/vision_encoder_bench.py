"""PyTorch timing of the vision encoder reference on a safetensors export (the same file
the C++ benchmark loads). Prints one JSON object: per-call milliseconds for each camera
count. torch.set_num_threads(--threads), default 1.

    /usr/bin/python3 tools/reference/vision_encoder_bench.py \
        --model models/vision-demo/encoder.safetensors --calls 30
"""
import argparse
import json
import statistics
import time

import numpy as np
import torch

import vision_encoder as ve


def load(path):
    with open(path, "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
        data = f.read()
    cfg = ve.EncoderConfig.from_metadata(header.pop("__metadata__"))
    model = ve.VisionEncoder(cfg).eval()
    state = {}
    for k, h in header.items():
        if h["dtype"] != "F32":
            raise SystemExit(f"{path}: {k} is {h['dtype']}; this benchmark reads F32 exports")
        b, e = h["data_offsets"]
        state[k] = torch.from_numpy(np.frombuffer(data[b:e], np.float32).reshape(h["shape"]).copy())
    model.load_state_dict(state)
    return model


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True)
    ap.add_argument("--calls", type=int, default=30)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--cameras", default="1,2")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    model = load(args.model)
    c = model.c
    ids = ve.tokenize("pick up the red cube and place it in the bowl", c.vocab, c.max_text_tokens)
    out = {"threads": torch.get_num_threads(), "torch": torch.__version__, "ms": {}}
    with torch.no_grad():
        for n in [int(v) for v in args.cameras.split(",")]:
            imgs = torch.randn(n, 3, c.image_size, c.image_size, generator=torch.Generator().manual_seed(n))
            for _ in range(5):
                model(imgs, ids)
            times = []
            for _ in range(args.calls):
                t0 = time.perf_counter()
                model(imgs, ids)
                times.append((time.perf_counter() - t0) * 1e3)
            out["ms"][str(n)] = times
            out.setdefault("median_ms", {})[str(n)] = statistics.median(times)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
