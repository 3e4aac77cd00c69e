#!/usr/bin/python3
"""Full-size DrifOv head: C++ (drift_head_bench) vs the PyTorch reference, side by side.

One run: generates full-size random weights (never committed) into --work-dir, then for
--rounds rounds runs the PyTorch reference and the C++ benchmark alternately (each with
--calls timed calls per variant), and prints medians over all calls, the C++/PyTorch
ratio, the measured SGEMM rates (the square 1024^3 SGEMM of the same run is the machine
rate) and the fraction of it the head achieves, the same for the head loaded with
`dtype: bf16` and its speed-up over the FP32 head, and finally (once, after the rounds) the
time from load to the first chunk and the resident memory per dtype.

    /usr/bin/python3 tests/bench/head/run_head_bench.py --build-dir build-head --threads 2

PyTorch runs in a child process whose environment differs in exactly these ways (printed):
OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE are unset, and with --torch-blas openblas (the
default) LD_LIBRARY_PATH points at Debian's OpenBLAS (libopenblas0-pthread) so that torch's
BLAS calls use an optimised SGEMM instead of the reference libblas3 that Debian's
alternatives may select.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(ROOT, "tools", "reference"))

FULL = dict(n_blocks=12, d_model=1024, n_heads=16, ffn_dim=4096, horizon=40, max_state_dim=132,
            max_action_dim=132, vl_dim=2048, n_embodiments=32, state_hidden=1024,
            decoder_hidden=1024)
N_IMAGE, N_TEXT, L, OFFSET, EMBODIMENT = 256, 64, 10, 4, 0
# Timed series of the C++ benchmark: key -> Google Benchmark name.
CPP_SERIES = {"new_features_ms": "BM_HeadNewFeatures", "cached_features_ms": "BM_HeadCachedFeatures",
              "bf16_new_features_ms": "BM_HeadNewFeaturesBf16",
              "bf16_cached_features_ms": "BM_HeadCachedFeaturesBf16"}
OPENBLAS_DIR = "/usr/lib/x86_64-linux-gnu/openblas-pthread"


def head_flops(c, n_img, n_txt, cached):
    """Multiply-adds x2 of every matrix product in one forward pass."""
    d, T, H, F = c["d_model"], 1 + c["horizon"], c["horizon"], c["ffn_dim"]
    A, S = c["max_action_dim"], n_img + n_txt
    f = 0
    for b in range(c["n_blocks"]):
        nb = n_img if b % 2 == 0 else n_txt
        f += 2 * T * d * 3 * d + 2 * T * d * d          # self qkv, out
        f += 2 * 2 * T * T * d                          # scores, context
        f += 2 * T * d * d * 2 + 2 * 2 * T * nb * d     # cross q, out; scores, context
        f += 2 * 2 * T * d * F                          # ffn
        if not cached:
            f += 2 * nb * d * 2 * d                     # cross K/V of the memory
    if not cached:
        f += 2 * S * c["vl_dim"] * d                    # vl projection
    f += 2 * (c["max_state_dim"] * c["state_hidden"] + c["state_hidden"] * d)
    f += 2 * H * (A * d + d * d + A * d)                # prefix encoder + mask embedding
    f += 2 * H * (d * c["decoder_hidden"] + c["decoder_hidden"] * A)
    return f


def make_weights(work):
    import torch
    import drifov_reference as ref
    from export_safetensors import export_head
    os.makedirs(work, exist_ok=True)
    path = os.path.join(work, "head.safetensors")
    stamp = os.path.join(work, "config.json")
    want = json.dumps(FULL, sort_keys=True)
    if os.path.exists(path) and os.path.exists(stamp) and open(stamp).read() == want:
        return
    torch.manual_seed(0)
    model = ref.DrifOvHead(ref.DrifOvConfig(**FULL))
    export_head(model, path, "F32")
    groups = lambda n: [{"name": "all", "mode": "min_max", "clip": 1.0,
                         "min": [-1.0] * n, "max": [1.0] * n}]
    with open(os.path.join(work, "stats.json"), "w") as f:
        json.dump({"state": groups(FULL["max_state_dim"]),
                   "action": groups(FULL["max_action_dim"])}, f)
    with open(stamp, "w") as f:
        f.write(want)


def torch_worker(args):
    """Runs in the child: loads the same safetensors weights into the reference module."""
    import numpy as np
    import torch
    import drifov_reference as ref
    torch.set_num_threads(args.threads)
    with open(os.path.join(args.work_dir, "head.safetensors"), "rb") as f:
        n = int.from_bytes(f.read(8), "little")
        header = json.loads(f.read(n))
        data = f.read()
    md = header.pop("__metadata__")
    cfg = ref.DrifOvConfig(**{k: (type(getattr(ref.DrifOvConfig, k))(
        float(v)) if k == "ln_eps" else (v == "1" if k == "prefix_conditioning" else int(v)))
        for k, v in md.items() if k != "format"})
    model = ref.DrifOvHead(cfg).eval()
    state = {k: torch.from_numpy(np.frombuffer(data, np.float32, count=math.prod(h["shape"]),
                                               offset=h["data_offsets"][0]).reshape(h["shape"]))
             for k, h in header.items()}
    model.load_state_dict(state)
    g = torch.Generator().manual_seed(7)
    S = N_IMAGE + N_TEXT
    vl = torch.randn(S, cfg.vl_dim, generator=g)
    is_image = torch.arange(S) < N_IMAGE
    valid = torch.ones(S, dtype=torch.bool)
    st = torch.randn(cfg.max_state_dim, generator=g) * 0.5
    prefix = torch.zeros(cfg.horizon, cfg.max_action_dim)
    mask = torch.zeros_like(prefix)
    prefix[:L] = torch.randn(L, cfg.max_action_dim, generator=g) * 0.5
    mask[:L] = 1
    out = {"new_features_ms": [], "cached_features_ms": [], "gemm": {}}
    with torch.no_grad():
        mem = model.memory_kv(vl, is_image, valid)
        for _ in range(2):
            model(vl, is_image, valid, st, EMBODIMENT, prefix, mask, L, OFFSET)
        for _ in range(args.calls):
            t0 = time.perf_counter()
            model(vl, is_image, valid, st, EMBODIMENT, prefix, mask, L, OFFSET)
            out["new_features_ms"].append((time.perf_counter() - t0) * 1e3)
            t0 = time.perf_counter()
            model(vl, is_image, valid, st, EMBODIMENT, prefix, mask, L, OFFSET, memory=mem)
            out["cached_features_ms"].append((time.perf_counter() - t0) * 1e3)
        for m, k, n in ((4096, 1024, 41), (1024, 4096, 41), (3072, 1024, 41), (1024, 1024, 1024)):
            # The head's linear layers compute x @ W^T with x [n, k], W [m, k] (torch layout).
            x = torch.randn(n, k)
            w = torch.randn(m, k)
            torch.nn.functional.linear(x, w)
            ts = []
            for _ in range(max(5, args.calls)):
                t0 = time.perf_counter()
                torch.nn.functional.linear(x, w)
                ts.append(time.perf_counter() - t0)
            out["gemm"][f"torch:{m}x{k}x{n}"] = 2 * m * k * n / statistics.median(ts) * 1e-9
    json.dump(out, sys.stdout)


def run_torch(args, env):
    cmd = [sys.executable, os.path.abspath(__file__), "--torch-worker", "--work-dir",
           args.work_dir, "--threads", str(args.threads), "--calls", str(args.calls)]
    if args.cpus:
        cmd = ["taskset", "-c", args.cpus] + cmd
    return json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                     text=True).stdout)


def run_cpp(args):
    env = dict(os.environ, DRIFT_HEAD_BENCH_DIR=args.work_dir,
               DRIFT_HEAD_BENCH_THREADS=str(args.threads),
               DRIFT_HEAD_BENCH_L=str(L), DRIFT_HEAD_BENCH_OFFSET=str(OFFSET),
               DRIFT_HEAD_BENCH_IMAGE=str(N_IMAGE), DRIFT_HEAD_BENCH_TEXT=str(N_TEXT))
    if args.cpus:
        env["DRIFT_HEAD_BENCH_CPUS"] = args.cpus
    exe = os.path.join(args.build_dir, "tests", "bench", "head", "drift_head_bench")
    cmd = [exe, f"--benchmark_repetitions={args.calls}", "--benchmark_format=json",
           "--benchmark_min_time=0.2", "--benchmark_filter=^BM_(Head(New|Cached)|Gemm)"]
    res = json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                    text=True).stdout)
    out = {k: [] for k in CPP_SERIES}
    out["gemm"] = {}
    kernels = {"0": "eigen", "1": "packed", "2": "packed-bf16"}
    for b in res["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        parts = b["name"].split("/")
        if parts[0] in CPP_SERIES.values():
            out[next(k for k, v in CPP_SERIES.items() if v == parts[0])].append(b["real_time"])
        elif parts[0] == "BM_Gemm":
            out["gemm"].setdefault(kernels[parts[4]] + ":" + "x".join(parts[1:4]),
                                   []).append(b["GFLOPS"])
    out["gemm"] = {k: statistics.median(v) for k, v in out["gemm"].items()}
    return out


def run_cpp_load(args):
    """Start to ready and resident memory, one fresh process per dtype."""
    env = dict(os.environ, DRIFT_HEAD_BENCH_DIR=args.work_dir,
               DRIFT_HEAD_BENCH_THREADS=str(args.threads),
               DRIFT_HEAD_BENCH_IMAGE=str(N_IMAGE), DRIFT_HEAD_BENCH_TEXT=str(N_TEXT))
    if args.cpus:
        env["DRIFT_HEAD_BENCH_CPUS"] = args.cpus
    exe = os.path.join(args.build_dir, "tests", "bench", "head", "drift_head_bench")
    out = {}
    for arg, name in (("0", "f32"), ("1", "bf16")):
        cmd = [exe, "--benchmark_format=json", f"--benchmark_filter=^BM_HeadLoad/{arg}/"]
        res = json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                        text=True).stdout)
        b = res["benchmarks"][0]
        out[name] = {"ready_ms": b["real_time"], "weights_MB": b["weights_MB"],
                     "resident_MB": b["resident_MB"]}
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build-head"))
    ap.add_argument("--work-dir", default=None)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cpus", default="", help="e.g. 0,1: pin both sides to these CPUs")
    ap.add_argument("--calls", type=int, default=7)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--torch-blas", choices=["openblas", "default"], default="openblas")
    ap.add_argument("--torch-worker", action="store_true")
    ap.add_argument("--skip-load", action="store_true",
                    help="do not measure start-to-ready time and resident memory")
    args = ap.parse_args()
    if args.work_dir is None:
        args.work_dir = os.path.join(args.build_dir, "bench_head")
    if args.torch_worker:
        return torch_worker(args)

    make_weights(args.work_dir)
    env = dict(os.environ)
    env.pop("OPENBLAS_CORETYPE", None)
    env.pop("OPENBLAS_L2_SIZE", None)
    if args.torch_blas == "openblas":
        env["LD_LIBRARY_PATH"] = OPENBLAS_DIR + (":" + env["LD_LIBRARY_PATH"]
                                                 if env.get("LD_LIBRARY_PATH") else "")
    print(f"threads={args.threads} cpus={args.cpus or 'unpinned'} calls/round={args.calls} "
          f"rounds={args.rounds}; torch env: OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset, "
          f"BLAS={args.torch_blas}" + (f" (LD_LIBRARY_PATH={OPENBLAS_DIR})"
                                       if args.torch_blas == "openblas" else ""))
    cpp = {k: [] for k in CPP_SERIES}
    cpp["gemm"] = []
    pt = {"new_features_ms": [], "cached_features_ms": [], "gemm": []}
    for r in range(args.rounds):
        for side, fn in (("torch", lambda: run_torch(args, env)), ("cpp", lambda: run_cpp(args))):
            res = fn()
            acc = pt if side == "torch" else cpp
            for k in acc:
                if k != "gemm":
                    acc[k] += res[k]
            acc["gemm"].append(res["gemm"])
            extra = ""
            if side == "cpp":
                extra = (f"; bf16 new {statistics.median(res['bf16_new_features_ms']):.1f} ms, "
                         f"cached {statistics.median(res['bf16_cached_features_ms']):.1f} ms")
            print(f"round {r} {side}: new {statistics.median(res['new_features_ms']):.1f} ms, "
                  f"cached {statistics.median(res['cached_features_ms']):.1f} ms{extra}",
                  flush=True)

    def gemm_median(acc):
        keys = acc["gemm"][0].keys()
        return {k: statistics.median(g[k] for g in acc["gemm"]) for k in keys}

    gemm = dict(gemm_median(cpp), **gemm_median(pt))
    machine_rate = max(v for k, v in gemm.items() if k.endswith("1024x1024x1024"))
    head_shape_rate = max(v for k, v in gemm.items()
                          if k.endswith("4096x1024x41") and "bf16" not in k)
    print("\nmedian per call (ms)        C++      PyTorch   PyTorch/C++   C++ bf16   bf16 speed-up")
    for key, label in (("new_features_ms", "new feature frame"),
                       ("cached_features_ms", "cached memory K/V")):
        c, p = statistics.median(cpp[key]), statistics.median(pt[key])
        b = statistics.median(cpp["bf16_" + key])
        print(f"  {label:22s} {c:8.1f} {p:10.1f} {p / c:10.2f}x {b:12.1f} {c / b:10.2f}x")
    print(f"\nSGEMM GFLOP/s, {args.threads} threads (median; m x k x n, n = tokens)")
    for k in sorted(gemm):
        print(f"  {k:28s} {gemm[k]:8.1f}")
    print(f"\nmachine SGEMM rate (best square 1024^3): {machine_rate:.1f} GFLOP/s; "
          f"best head-shape rate (4096x1024x41): {head_shape_rate:.1f} GFLOP/s")
    for key, cached in (("new_features_ms", False), ("cached_features_ms", True)):
        fl = head_flops(FULL, N_IMAGE, N_TEXT, cached)
        rate = fl / (statistics.median(cpp[key]) * 1e-3) * 1e-9
        print(f"  head {key[:-3]}: {fl / 1e9:.2f} GFLOP/call, {rate:.1f} GFLOP/s = "
              f"{100 * rate / machine_rate:.0f}% of the machine rate, "
              f"{100 * rate / head_shape_rate:.0f}% of the head-shape rate")
    for key, cached in (("new_features_ms", False), ("cached_features_ms", True)):
        fl = head_flops(FULL, N_IMAGE, N_TEXT, cached)
        rate = fl / (statistics.median(cpp["bf16_" + key]) * 1e-3) * 1e-9
        print(f"  bf16 head {key[:-3]}: {rate:.1f} GFLOP/s = "
              f"{100 * rate / machine_rate:.0f}% of the FP32 machine rate")
    if not args.skip_load:
        print("\nstart to ready (load + first chunk) and resident memory, fresh process each")
        for name, m in run_cpp_load(args).items():
            print(f"  {name:5s} ready in {m['ready_ms']:8.0f} ms; linear weights "
                  f"{m['weights_MB']:7.1f} MB, resident added by the head {m['resident_MB']:7.1f} MB"
                  f" = {m['resident_MB'] / m['weights_MB']:.2f}x")


if __name__ == "__main__":
    main()
