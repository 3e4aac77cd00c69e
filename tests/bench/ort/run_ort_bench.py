#!/usr/bin/python3
"""Full-size DrifOv head: C++ (drift_head_bench) vs PyTorch vs ONNX Runtime (CPU provider).

One run: the full-size random head of tests/bench/head (run_head_bench.make_weights: same
shapes, same seed, never committed) is exported once with torch.onnx.export (opset --opset,
the reference module with the benchmark's embodiment sliced out and L / offset fixed, so
that the graph holds exactly the weights the C++ head keeps), then for --rounds rounds the
PyTorch reference, the C++ benchmark binary and ONNX Runtime (onnxruntime-node from npm,
intra-op threads = --threads, inter-op 1, sequential, all graph optimisations) run one after
the other, --calls timed calls each. Printed: medians over all calls of a new feature frame
(the whole forward pass), the ratios, and how far ONNX Runtime's output is from PyTorch's on
the same inputs.

    /usr/bin/python3 tests/bench/ort/run_ort_bench.py --build-dir build --threads 2

onnxruntime-node is installed with `npm install --ignore-scripts onnxruntime-node` into
--node-dir when missing (its install script downloads GPU providers; the CPU binaries are in
the package itself). The C++ side is the head's own benchmark binary
(tests/bench/head/drift_head_bench, built in --build-dir); PyTorch runs in the child process
of run_head_bench.py with its OpenBLAS environment.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tests", "bench", "head"))
sys.path.insert(0, os.path.join(ROOT, "tools", "reference"))

import run_head_bench as hb  # noqa: E402  (shapes, weights, the PyTorch and C++ runners)

# FP32 everywhere, but the three runtimes sum the K <= 4096 products of every layer in
# different orders (blocked GEMMs, fused attention), through 12 residual blocks: the
# difference is rounding, a few 1e-6 of the output's scale per layer; 1e-3 of the largest
# output magnitude leaves room for that on any x86 CPU and still catches a wrong graph
# (a dropped mask, a wrong embodiment or offset changes the output at the 1e-1 scale).
REL_TOL = 1e-3


def load_reference(work):
    import numpy as np
    import torch
    import drifov_reference as ref
    with open(os.path.join(work, "head.safetensors"), "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
        data = f.read()
    md = header.pop("__metadata__")
    cfg = ref.DrifOvConfig(**{k: (float(v) if k == "ln_eps" else
                                  (v == "1" if k == "prefix_conditioning" else int(v)))
                              for k, v in md.items() if k != "format"})
    model = ref.DrifOvHead(cfg).eval()
    state = {k: torch.from_numpy(np.frombuffer(data, np.float32, count=math.prod(h["shape"]),
                                               offset=h["data_offsets"][0]).reshape(h["shape"]))
             for k, h in header.items()}
    model.load_state_dict(state)
    return model, cfg


def inputs_like_the_torch_bench(cfg):
    """The inputs run_head_bench's PyTorch worker times (same generator, same order)."""
    import torch
    g = torch.Generator().manual_seed(7)
    S = hb.N_IMAGE + hb.N_TEXT
    vl = torch.randn(S, cfg.vl_dim, generator=g)
    is_image = torch.arange(S) < hb.N_IMAGE
    valid = torch.ones(S, dtype=torch.bool)
    st = torch.randn(cfg.max_state_dim, generator=g) * 0.5
    prefix = torch.zeros(cfg.horizon, cfg.max_action_dim)
    mask = torch.zeros_like(prefix)
    prefix[:hb.L] = torch.randn(hb.L, cfg.max_action_dim, generator=g) * 0.5
    mask[:hb.L] = 1
    return vl, is_image, valid, st, prefix, mask


def export(work, onnx_path, opset):
    """Child process: writes onnx_path, the inputs (raw files + inputs.json) and PyTorch's
    output on them (reference.f32)."""
    import torch
    import drifov_reference as ref
    model, cfg = load_reference(work)
    e = hb.EMBODIMENT
    with torch.no_grad():
        # Only the benchmark's embodiment, as the C++ head loads it (index 0 afterwards).
        for m in model.modules():
            if isinstance(m, ref.EmbodimentLinear):
                m.w = torch.nn.Parameter(m.w[e:e + 1].clone())
                m.b = torch.nn.Parameter(m.b[e:e + 1].clone())

    class Head(torch.nn.Module):
        def __init__(self, inner):
            super().__init__()
            self.inner = inner

        def forward(self, vl, is_image, valid, state, prefix, mask):
            return self.inner(vl, is_image, valid, state, 0, prefix, mask, hb.L, hb.OFFSET)

    head = Head(model).eval()
    args = inputs_like_the_torch_bench(cfg)
    names = ["vl_tokens", "is_image", "token_valid", "state", "prefix", "prefix_mask"]
    with torch.no_grad():
        out = head(*args)
        torch.onnx.export(head, args, onnx_path, opset_version=opset, input_names=names,
                          output_names=["chunk"], do_constant_folding=True)
    spec = {}
    for name, t in zip(names, args):
        fname = name + ".bin"
        arr = t.numpy().astype("uint8" if t.dtype == torch.bool else "float32")
        arr.tofile(os.path.join(os.path.dirname(onnx_path), fname))
        spec[name] = {"file": fname, "dtype": "bool" if t.dtype == torch.bool else "float32",
                      "shape": list(t.shape)}
    with open(os.path.join(os.path.dirname(onnx_path), "inputs.json"), "w") as f:
        json.dump(spec, f)
    out.numpy().astype("float32").tofile(os.path.join(os.path.dirname(onnx_path),
                                                      "reference.f32"))


def ensure_ort(node_dir):
    pkg = os.path.join(node_dir, "node_modules", "onnxruntime-node")
    if not os.path.isdir(pkg):
        os.makedirs(node_dir, exist_ok=True)
        print(f"installing onnxruntime-node into {node_dir} (npm, --ignore-scripts)", flush=True)
        subprocess.run(["npm", "install", "--ignore-scripts", "--no-audit", "--no-fund",
                        "--prefix", node_dir, "onnxruntime-node"], check=True,
                       stdout=subprocess.DEVNULL)
    with open(os.path.join(pkg, "package.json")) as f:
        return json.load(f)["version"]


def run_ort(args, onnx_path):
    env = dict(os.environ, NODE_PATH=os.path.join(args.node_dir, "node_modules"))
    cmd = ["node", os.path.join(HERE, "ort_runner.js"), onnx_path,
           os.path.join(os.path.dirname(onnx_path), "inputs.json"), str(args.threads),
           str(args.calls)]
    if args.cpus:
        cmd = ["taskset", "-c", args.cpus] + cmd
    return json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                     text=True).stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build"))
    ap.add_argument("--work-dir", default=None, help="weights and the export "
                    "(default BUILD/bench_head, shared with tests/bench/head)")
    ap.add_argument("--node-dir", default="/tmp/drift-ort-node")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cpus", default="", help="e.g. 0,1: pin all three to these CPUs")
    ap.add_argument("--calls", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--opset", type=int, default=14)
    ap.add_argument("--export-only", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.work_dir is None:
        args.work_dir = os.path.join(args.build_dir, "bench_head")
    if args.export_only:
        return export(args.work_dir, args.export_only, args.opset)

    import numpy as np
    hb.make_weights(args.work_dir)
    ort_version = ensure_ort(args.node_dir)
    onnx_dir = os.path.join(args.work_dir, f"onnx-opset{args.opset}")
    onnx_path = os.path.join(onnx_dir, "drifov_head.onnx")
    if not os.path.exists(os.path.join(onnx_dir, "reference.f32")):
        os.makedirs(onnx_dir, exist_ok=True)
        print(f"exporting {onnx_path} (torch.onnx.export, opset {args.opset})", flush=True)
        subprocess.run([sys.executable, os.path.abspath(__file__), "--work-dir", args.work_dir,
                        "--opset", str(args.opset), "--export-only", onnx_path], check=True)
    env = dict(os.environ)
    env.pop("OPENBLAS_CORETYPE", None)
    env.pop("OPENBLAS_L2_SIZE", None)
    env["LD_LIBRARY_PATH"] = hb.OPENBLAS_DIR + (":" + env["LD_LIBRARY_PATH"]
                                                if env.get("LD_LIBRARY_PATH") else "")
    with open("/proc/loadavg") as f:
        load0 = " ".join(f.read().split()[:3])
    print(f"threads={args.threads} cpus={args.cpus or 'unpinned'} calls/round={args.calls} "
          f"rounds={args.rounds}; onnxruntime-node {ort_version}; load average {load0}")
    hb_args = argparse.Namespace(build_dir=args.build_dir, work_dir=args.work_dir,
                                 threads=args.threads, calls=args.calls, cpus=args.cpus)
    times = {"cpp": [], "cpp_bf16": [], "torch": [], "ort": []}
    ort_out = None
    for r in range(args.rounds):
        for side in ("torch", "cpp", "ort"):
            if side == "torch":
                res = hb.run_torch(hb_args, env)
            elif side == "cpp":
                res = hb.run_cpp(hb_args)
            else:
                res = run_ort(args, onnx_path)
                ort_out = res
            times[side] += res["new_features_ms"]
            print(f"round {r} {side:5s}: new feature frame "
                  f"{statistics.median(res['new_features_ms']):8.1f} ms", flush=True)
            if side == "cpp" and res.get("bf16_new_features_ms"):
                # The BF16 head (VDPBF16PS where the CPU has it) in the same drift_head_bench run.
                times["cpp_bf16"] += res["bf16_new_features_ms"]
                print(f"round {r} cpp bf16: new feature frame "
                      f"{statistics.median(res['bf16_new_features_ms']):8.1f} ms", flush=True)
    with open("/proc/loadavg") as f:
        load1 = " ".join(f.read().split()[:3])
    ref_out = np.fromfile(os.path.join(onnx_dir, "reference.f32"), dtype=np.float32)
    got = np.asarray(ort_out["output"], dtype=np.float32)
    rel = float(np.max(np.abs(got - ref_out)) / np.max(np.abs(ref_out)))
    med = {k: statistics.median(v) for k, v in times.items() if v}
    print(f"\nload average at end {load1}")
    print("median per call, new feature frame (ms):")
    for k, label in (("cpp", "C++ (drift_head_bench)"), ("torch", "PyTorch"),
                     ("ort", "ONNX Runtime CPU")):
        print(f"  {label:24s} {med[k]:8.1f}")
    if "cpp_bf16" in med:
        print(f"  {'C++ BF16 head':24s} {med['cpp_bf16']:8.1f}   "
              f"(ONNX Runtime FP32 / C++ BF16 {med['ort'] / med['cpp_bf16']:.2f}x)")
    print(f"  ONNX Runtime / C++ {med['ort'] / med['cpp']:.2f}x, "
          f"PyTorch / ONNX Runtime {med['torch'] / med['ort']:.2f}x")
    print(f"ONNX Runtime vs PyTorch output (same inputs): max |diff| / max |ref| = {rel:.2e} "
          f"(tolerance {REL_TOL:g}): {'agree' if rel <= REL_TOL else 'DISAGREE'}")
    if rel > REL_TOL:
        sys.exit(1)


if __name__ == "__main__":
    main()
