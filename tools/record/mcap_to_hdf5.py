#!/usr/bin/python3
"""Converts driftd recordings (MCAP, docs/recording.md) into one HDF5 dataset in the
robomimic / LIBERO layout:

    data                         attrs: total (samples), env_args (JSON), format
    data/demo_N                  attrs: num_samples, source (recording path), action_hz
    data/demo_N/actions          [T, J] commanded joint positions, one per action step
    data/demo_N/obs/joint_pos    [T, J] measured joint positions at the step's first tick
    data/demo_N/obs/joint_vel    [T, J]
    data/demo_N/obs/joint_effort [T, J]
    data/demo_N/policy_rows      [T, J] the executed chunk's row for the step (NaN: none held)
    data/demo_N/rewards, dones   [T] zeros; dones[-1] = 1
    data/demo_N/step, tick       [T] action step and motor tick of each sample
  hal.type mujoco recordings (the /drift/truth channel) add:
    data/demo_N/obs/cube_pose    [T, 7] the cube's x y z qw qx qy qz the step's first tick saw
    data/demo_N/obs/mujoco_tokens [T, S, D] the `mujoco` feature source's tokens (--tokens D)
    data/demo_N/rewards          [T] the success detector (1 while the cube is placed)
    data/demo_N attrs            success (at the end), succeeded (ever), seed (hal.mujoco.seed)

One sample per action step k (the first recorded tick of the step, where the interpolation is at
the row itself): obs = the state the executor read on that tick, action = the command it wrote
(after the safety filter), so a demonstration is what the robot was told, at the rate the policy
plans. Recordings are taken in the order given, one demo each.

    /usr/bin/python3 tools/record/mcap_to_hdf5.py OUT.hdf5 rec1.mcap [rec2.mcap ...]
    /usr/bin/python3 tools/record/mcap_to_hdf5.py --tokens 256 OUT.hdf5 recordings/*.mcap
"""
import argparse
import json
import os
import sys

import h5py
import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from mcap_read import Recording  # noqa: E402


def recorded_config(rec):
    """The recorded config file (the config.yaml attachment), parsed; {} if absent."""
    text = rec.attachments.get("config.yaml")
    if text is None:
        return {}
    return yaml.safe_load(text.decode("utf-8")) or {}


def truth_arrays(rec, steps):
    """obs/cube_pose [T, 7] (NaN where a step has no sample) and the per-step success flag
    from /drift/truth, or None for a recording without it (hal.type other than mujoco)."""
    truth = {m["k"]: m for m in rec.topic("/drift/truth")}
    if not truth:
        return None
    pose = np.full((len(steps), 7), np.nan)
    success = np.zeros(len(steps))
    for i, k in enumerate(steps):
        m = truth.get(k)
        if m is not None:
            pose[i, :3] = m["cube_pos"]
            pose[i, 3:] = m["cube_quat"]
            success[i] = 1.0 if m["success"] else 0.0
    last = truth[max(truth)]
    return {"cube_pose": pose, "success_t": success, "success": bool(last["success"]),
            "succeeded": bool(last["succeeded"])}


def episode_arrays(path):
    """Per-step arrays of one recording (see the module docstring)."""
    rec = Recording(path)
    act = rec.topic("/drift/activation")[0]
    r = int(act["ticks_per_step"])
    chunks = {}
    for c in rec.topic("/drift/chunk"):
        if c["captured"]:
            chunks[c["seq"]] = c
    first = {}
    for t in rec.topic("/drift/tick"):
        k = t["k"]
        if k not in first or t["tick"] < first[k]["tick"]:
            first[k] = t
    steps = sorted(first)
    J = int(act["joints"])
    cfg = recorded_config(rec)
    hal = cfg.get("hal") or {}

    def col(key, sub):
        return np.array([[np.nan if v is None else v for v in first[k][key][sub]] for k in steps],
                        dtype=np.float64).reshape(len(steps), J)

    rows = np.full((len(steps), J), np.nan)
    for i, k in enumerate(steps):
        c = chunks.get(first[k]["seq"])
        if c is not None and c["start_step"] <= k < c["start_step"] + c["rows"]:
            rows[i] = c["data"][k - c["start_step"]]
    return {
        "actions": col("command", "position"),
        "joint_pos": col("state", "position"),
        "joint_vel": col("state", "velocity"),
        "joint_effort": col("state", "effort"),
        "policy_rows": rows,
        "step": np.array(steps, dtype=np.int64),
        "tick": np.array([first[k]["tick"] for k in steps], dtype=np.int64),
        "action_hz": float(act["motor_hz"]) / r,
        "config": act["config_path"],
        "hal": hal.get("type", ""),
        "seed": (hal.get("mujoco") or {}).get("seed"),
        "truth": truth_arrays(rec, steps),
    }


def convert(out, paths, tokens=0, image_tokens=4, text_tokens=2):
    """Writes OUT; with tokens > 0 (the head's vl_dim) also obs/mujoco_tokens."""
    total = 0
    if tokens:
        sys.path.insert(0, os.path.join(HERE, "..", "reference", "train"))
        from mujoco_features import tokens_from_cube_pose
    with h5py.File(out, "w") as f:
        data = f.create_group("data")
        env = None
        for n, p in enumerate(paths):
            e = episode_arrays(p)
            g = data.create_group(f"demo_{n}")
            T = len(e["step"])
            g.attrs["num_samples"] = T
            g.attrs["source"] = os.path.abspath(p)
            g.attrs["action_hz"] = e["action_hz"]
            g.create_dataset("actions", data=e["actions"])
            obs = g.create_group("obs")
            for k in ("joint_pos", "joint_vel", "joint_effort"):
                obs.create_dataset(k, data=e[k])
            tr = e["truth"]
            if tr is not None:
                obs.create_dataset("cube_pose", data=tr["cube_pose"])
                if tokens:
                    obs.create_dataset("mujoco_tokens", data=tokens_from_cube_pose(
                        tr["cube_pose"], tokens, image_tokens, text_tokens))
                g.attrs["success"] = tr["success"]
                g.attrs["succeeded"] = tr["succeeded"]
            if e["seed"] is not None:
                g.attrs["seed"] = int(e["seed"])
            g.create_dataset("policy_rows", data=e["policy_rows"])
            g.create_dataset("rewards", data=tr["success_t"] if tr is not None else np.zeros(T))
            dones = np.zeros(T, dtype=np.int64)
            if T:
                dones[-1] = 1
            g.create_dataset("dones", data=dones)
            g.create_dataset("step", data=e["step"])
            g.create_dataset("tick", data=e["tick"])
            total += T
            if env is None:
                env = {"env_name": "drift-rt", "type": "driftd",
                       "env_kwargs": {"config": e["config"], "action_hz": e["action_hz"],
                                      "hal": e["hal"]}}
                if tr is not None:
                    env["env_kwargs"]["obs"] = {
                        "joint_pos": "measured joint positions (rad) at the step's first tick",
                        "cube_pose": "cube x y z (m), qw qx qy qz, same instant",
                        "mujoco_tokens": "docs/mujoco_features.md" if tokens else None}
                    if tokens:
                        env["env_kwargs"]["mujoco_tokens"] = {
                            "vl_dim": tokens, "image_tokens": image_tokens,
                            "text_tokens": text_tokens}
        data.attrs["total"] = total
        data.attrs["env_args"] = json.dumps(env or {})
        data.attrs["format"] = "robomimic"
    return total


def load_episodes(path, horizon):
    """The trainer's episode arrays (tools/reference/train/dataset.py DemoDataset) from a
    converted file: state [E, T, J] (obs/joint_pos), chunk [E, T, H, J] (the next H actions,
    the last one repeated past the end), goal [E, T] (0: recordings carry no goal index).
    Episodes are cut to the shortest one (the trainer's arrays are rectangular)."""
    with h5py.File(path, "r") as f:
        demos = sorted(f["data"].keys(), key=lambda s: int(s.split("_")[1]))
        acts = [f["data"][d]["actions"][()] for d in demos]
        states = [f["data"][d]["obs"]["joint_pos"][()] for d in demos]
    T = min(len(a) for a in acts)
    E, J = len(acts), acts[0].shape[1]
    chunk = np.zeros((E, T, horizon, J), dtype=np.float32)
    for e, a in enumerate(acts):
        idx = np.minimum(np.arange(T)[:, None] + np.arange(horizon)[None, :], len(a) - 1)
        chunk[e] = a[idx]
    return {"state": np.stack([s[:T] for s in states]).astype(np.float32), "chunk": chunk,
            "goal": np.zeros((E, T), dtype=np.int64)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out", help="the HDF5 file to write")
    ap.add_argument("recordings", nargs="+", help="MCAP files, one demo each")
    ap.add_argument("--tokens", type=int, default=0, metavar="VL_DIM",
                    help="also write obs/mujoco_tokens of this width (hal.type mujoco)")
    ap.add_argument("--image-tokens", type=int, default=4)
    ap.add_argument("--text-tokens", type=int, default=2)
    a = ap.parse_args()
    total = convert(a.out, a.recordings, a.tokens, a.image_tokens, a.text_tokens)
    print(f"{a.out}: {len(a.recordings)} demos, {total} samples")


if __name__ == "__main__":
    main()
