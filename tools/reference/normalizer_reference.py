"""Reference of the C++ normalizer (policy/head/normalizer.cpp), in float32 numpy.

Stats file (JSON): {"state": [group...], "action": [group...]}; a group is
{"name", "mode": "min_max"|"percentile"|"mean_std"|"identity", "clip": <number, optional>,
 "min", "max", "mean", "std", "q01", "q99": [dim floats]}. Groups are concatenated in order.
"""
import numpy as np

EPS = np.float32(1e-6)


def _params(g):
    mode = g["mode"]
    if mode == "min_max":
        return np.asarray(g["min"], np.float32), np.asarray(g["max"], np.float32)
    if mode == "percentile":
        return np.asarray(g["q01"], np.float32), np.asarray(g["q99"], np.float32)
    if mode == "mean_std":
        return np.asarray(g["mean"], np.float32), np.asarray(g["std"], np.float32)
    n = len(g["min"]) if "min" in g else len(g["mean"])
    return np.zeros(n, np.float32), np.ones(n, np.float32)


def normalize(groups, x):
    x = np.asarray(x, np.float32)
    out, i = [], 0
    for g in groups:
        a, b = _params(g)
        v = x[..., i:i + len(a)]
        i += len(a)
        if g["mode"] in ("min_max", "percentile"):
            r = b - a
            y = np.where(r > EPS, np.float32(2) * (v - a) / np.where(r > EPS, r, 1) - np.float32(1),
                         np.float32(0))
        elif g["mode"] == "mean_std":
            y = np.where(b > EPS, (v - a) / np.where(b > EPS, b, 1), np.float32(0))
        else:
            y = v.copy()
        if "clip" in g:
            c = np.float32(g["clip"])
            y = np.clip(y, -c, c)
        out.append(y.astype(np.float32))
    return np.concatenate(out, axis=-1)


def unnormalize(groups, y):
    y = np.asarray(y, np.float32)
    out, i = [], 0
    for g in groups:
        a, b = _params(g)
        v = y[..., i:i + len(a)]
        i += len(a)
        if "clip" in g:
            c = np.float32(g["clip"])
            v = np.clip(v, -c, c)
        if g["mode"] in ("min_max", "percentile"):
            r = b - a
            x = np.where(r > EPS, (v + np.float32(1)) * np.float32(0.5) * r + a, a)
        elif g["mode"] == "mean_std":
            x = np.where(b > EPS, v * b + a, a)
        else:
            x = v.copy()
        out.append(x.astype(np.float32))
    return np.concatenate(out, axis=-1)
