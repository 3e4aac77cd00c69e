#!/usr/bin/python3
"""Built-in vision encoder: C++ (drift_encoder_bench) vs the PyTorch reference, side by side
on the same weights (models/vision-demo/encoder.safetensors, 224 x 224), 1 intra-op thread.

For --rounds rounds it runs the PyTorch timing (tools/reference/vision_encoder_bench.py,
torch.set_num_threads(1), --calls calls per camera count) and the C++ benchmark (--calls
repetitions, each the mean of Google Benchmark's iterations) alternately, then prints the
medians over all calls, the PyTorch / C++ ratio and the load average around the runs.

    /usr/bin/python3 tests/bench/encoder/run_encoder_bench.py --build-dir build-enc

PyTorch runs in a child process whose environment differs in exactly these ways (printed):
OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE are unset, OPENBLAS_NUM_THREADS=1 (torch's
set_num_threads(1) does not reach an OpenBLAS it was not built against), and with
--torch-blas openblas (the
default) LD_LIBRARY_PATH points at Debian's OpenBLAS so that torch's BLAS calls use an
optimised SGEMM (as tests/bench/head/run_head_bench.py does).
"""
import argparse
import json
import os
import statistics
import subprocess

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
REF = os.path.join(ROOT, "tools", "reference")
OPENBLAS_DIR = "/usr/lib/x86_64-linux-gnu/openblas-pthread"


def run_torch(args, env):
    cmd = ["/usr/bin/python3", os.path.join(REF, "vision_encoder_bench.py"), "--model", args.model,
           "--calls", str(args.calls), "--threads", "1", "--cameras", "1,2"]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True, cwd=REF).stdout
    return {int(k): v for k, v in json.loads(out)["ms"].items()}


def run_cpp(args):
    exe = os.path.join(args.build_dir, "tests", "bench", "encoder", "drift_encoder_bench")
    env = dict(os.environ, DRIFT_ENCODER_BENCH_MODEL=args.model, DRIFT_ENCODER_BENCH_THREADS="1")
    cmd = [exe, f"--benchmark_repetitions={args.calls}", "--benchmark_format=json",
           "--benchmark_min_time=0.2", "--benchmark_filter=BM_Encode"]
    res = json.loads(subprocess.run(cmd, env=env, check=True, capture_output=True,
                                    text=True).stdout)
    out = {1: [], 2: []}
    for b in res["benchmarks"]:
        if b.get("run_type") != "iteration":
            continue
        cams = int(b["name"].split("cameras:")[1].split("/")[0])
        out[cams].append(b["real_time"])  # ms (the benchmark's unit)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build-dir", default=os.path.join(ROOT, "build-enc"))
    ap.add_argument("--model", default=os.path.join(ROOT, "models", "vision-demo", "encoder.safetensors"))
    ap.add_argument("--calls", type=int, default=15)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--torch-blas", choices=["openblas", "default"], default="openblas")
    args = ap.parse_args()
    env = dict(os.environ)
    env.pop("OPENBLAS_CORETYPE", None)
    env.pop("OPENBLAS_L2_SIZE", None)
    # torch.set_num_threads() does not reach an OpenBLAS that torch was not built against.
    env["OPENBLAS_NUM_THREADS"] = "1"
    if args.torch_blas == "openblas":
        env["LD_LIBRARY_PATH"] = OPENBLAS_DIR + (":" + env["LD_LIBRARY_PATH"]
                                                 if env.get("LD_LIBRARY_PATH") else "")
    print(f"calls={args.calls} rounds={args.rounds}; torch env: OPENBLAS_CORETYPE and "
          f"OPENBLAS_L2_SIZE unset, OPENBLAS_NUM_THREADS=1, BLAS={args.torch_blas}"
          + (f" (LD_LIBRARY_PATH={OPENBLAS_DIR})" if args.torch_blas == "openblas" else ""))
    load_before = os.getloadavg()
    times = {"torch": {1: [], 2: []}, "cpp": {1: [], 2: []}}
    for r in range(args.rounds):
        for side, fn in (("torch", lambda: run_torch(args, env)), ("cpp", lambda: run_cpp(args))):
            for cams, v in fn().items():
                times[side][cams].extend(v)
        print(f"round {r + 1}/{args.rounds} done, load average {os.getloadavg()[0]:.2f}")
    load_after = os.getloadavg()
    print(f"load average (1/5/15 min) before: {load_before[0]:.2f} {load_before[1]:.2f} "
          f"{load_before[2]:.2f}; after: {load_after[0]:.2f} {load_after[1]:.2f} "
          f"{load_after[2]:.2f}; {os.cpu_count()} CPUs")
    print("| cameras (224x224) | C++ encode() median | PyTorch reference median | PyTorch / C++ |")
    print("|---|---|---|---|")
    summary = {}
    for cams in (1, 2):
        c = statistics.median(times["cpp"][cams])
        t = statistics.median(times["torch"][cams])
        summary[cams] = {"cpp_ms": c, "torch_ms": t, "ratio": t / c,
                         "n_cpp": len(times["cpp"][cams]), "n_torch": len(times["torch"][cams])}
        print(f"| {cams} | {c:.2f} ms (n={len(times['cpp'][cams])}) | {t:.2f} ms "
              f"(n={len(times['torch'][cams])}) | {t / c:.2f}x |")
    print(json.dumps({"summary": summary, "load_before": load_before, "load_after": load_after}))


if __name__ == "__main__":
    main()
