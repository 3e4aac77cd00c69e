#!/usr/bin/env python3
"""Sets string entries of a safetensors file's __metadata__ in place, tensors byte-identical.

The format: an 8-byte little-endian header length N, N bytes of JSON header (tensor dtype,
shape and data_offsets relative to the end of the header, plus __metadata__), then the data.
Offsets are relative to the data section, so only the header is rewritten; it is padded with
spaces to a multiple of 8 bytes (alignment of the data section).

    /usr/bin/python3 tools/reference/set_head_metadata.py models/sim-demo/head.safetensors \\
        max_offset_steps=39
"""
import argparse
import hashlib
import json
import os
import struct
import sys


def read(path):
    with open(path, "rb") as f:
        blob = f.read()
    (n,) = struct.unpack("<Q", blob[:8])
    header = json.loads(blob[8:8 + n].decode("utf-8"))
    return header, blob[8 + n:]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("path")
    ap.add_argument("entries", nargs="+", help="key=value")
    args = ap.parse_args()
    header, data = read(args.path)
    md = header.setdefault("__metadata__", {})
    for e in args.entries:
        k, sep, v = e.partition("=")
        if not sep or not k:
            sys.exit(f"{e!r}: expected key=value")
        md[k] = v
    text = json.dumps(header, separators=(",", ":")).encode("utf-8")
    text += b" " * (-len(text) % 8)
    tmp = args.path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(text)) + text + data)
    check, data2 = read(tmp)
    if hashlib.sha256(data2).digest() != hashlib.sha256(data).digest() or \
            {k: v for k, v in check.items() if k != "__metadata__"} != \
            {k: v for k, v in header.items() if k != "__metadata__"}:
        os.unlink(tmp)
        sys.exit("rewrite changed the tensors; file left as it was")
    os.replace(tmp, args.path)
    print(f"{args.path}: __metadata__ {', '.join(args.entries)}; "
          f"{len(data)} data bytes unchanged")


if __name__ == "__main__":
    main()
