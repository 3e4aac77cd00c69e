"""Scaled float32 comparison shared by the reference tests and the golden checks.

Two float32 computations of the same function (PyTorch on another CPU, another kernel, a
batched vs a per-sample route) round every dot product differently, by an amount that scales
with the values, not with 1. So results are compared as

    |got - ref| <= rtol * max|ref| + atol,   atol = eps_f32 * reduction,

where `reduction` is the longest dot product behind a value (its worst-case rounding is about
reduction * eps relative to O(1) terms). tests/support/float_compare.hpp is the C++ twin.
"""
import numpy as np

F32_EPS = float(np.finfo(np.float32).eps)


def scaled_bound(ref, rtol, reduction):
    ref = np.asarray(ref, dtype=np.float64)
    scale = float(np.max(np.abs(ref))) if ref.size else 0.0
    return rtol * scale + F32_EPS * reduction


def max_err(got, ref):
    got = np.asarray(got, dtype=np.float64)
    ref = np.asarray(ref, dtype=np.float64)
    if got.shape != ref.shape:
        return float("inf")
    if not got.size:
        return 0.0
    err = np.abs(got - ref)
    return float("inf") if not np.all(np.isfinite(err)) else float(err.max())


def close_scaled(got, ref, rtol, reduction):
    """(ok, max |got - ref|, bound); accepts numpy arrays and CPU torch tensors."""
    got = got.detach().numpy() if hasattr(got, "detach") else got
    ref = ref.detach().numpy() if hasattr(ref, "detach") else ref
    err, bound = max_err(got, ref), scaled_bound(ref, rtol, reduction)
    return err <= bound, err, bound
