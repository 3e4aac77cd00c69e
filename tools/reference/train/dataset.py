"""Demonstration dataset: expert episodes -> (observation tokens, state, action chunk) in the
head's normalized units, and the normalization statistics in the C++ stats format
(policy/head/normalizer.hpp)."""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import normalizer_reference as nref  # noqa: E402

from expert import generate_episodes  # noqa: E402
from sim_features import sim_tokens  # noqa: E402


def compute_stats(states, actions, names=("arm",)):
    """min_max statistics of the state and action joint positions, one group each (the
    head maps [min, max] to [-1, 1]; no clip, so it may still command outside it)."""
    def group(x):
        x = x.reshape(-1, x.shape[-1]).astype(np.float64)
        return {"name": names[0], "mode": "min_max",
                "min": [float(v) for v in x.min(axis=0)],
                "max": [float(v) for v in x.max(axis=0)]}
    return {"state": [group(states)], "action": [group(actions)]}


class DemoDataset:
    """All samples of a set of episodes, as torch tensors on the CPU.

    vl_table [G, S, D] holds the tokens of each scene goal (the observation is a lookup by
    goal index); state [N, S_d] and chunk [N, H, A] are normalized and zero-padded to the
    model's max dims; episode/step index every sample so that earlier observations of the
    same episode can be found (model-generated prefixes)."""

    def __init__(self, episodes, spec, stats, vl_dim, max_state_dim, max_action_dim,
                 image_tokens=4, text_tokens=2):
        E, T, J = episodes["state"].shape
        H = episodes["chunk"].shape[2]
        toks = [sim_tokens(g, vl_dim, spec.task_id, image_tokens, text_tokens)
                for g in spec.goals]
        self.vl_table = torch.from_numpy(np.stack([t[0] for t in toks]))
        self.is_image = torch.from_numpy(toks[0][1])
        self.tok_valid = torch.from_numpy(toks[0][2])
        s = nref.normalize(stats["state"], episodes["state"].reshape(-1, J))
        a = nref.normalize(stats["action"], episodes["chunk"].reshape(-1, J))
        self.state = torch.zeros(E * T, max_state_dim)
        self.state[:, :J] = torch.from_numpy(s)
        self.chunk = torch.zeros(E * T, H, max_action_dim)
        self.chunk[:, :, :J] = torch.from_numpy(a.reshape(E * T, H, J))
        self.valid = torch.zeros(H, max_action_dim)
        self.valid[:, :J] = 1.0
        self.goal = torch.from_numpy(episodes["goal"].reshape(-1))
        self.episode = torch.arange(E).repeat_interleave(T)
        self.step = torch.arange(T).repeat(E)
        self.steps_per_episode = T
        self.n = E * T

    def batch(self, idx):
        B = idx.shape[0]
        return {"vl": self.vl_table[self.goal[idx]],
                "is_image": self.is_image.expand(B, -1),
                "tok_valid": self.tok_valid.expand(B, -1),
                "state": self.state[idx], "chunk": self.chunk[idx],
                "valid": self.valid.expand(B, -1, -1)}


def build(spec, params, cfg_data, horizon, seed):
    """Generates the training and validation episodes (disjoint seeds)."""
    # data.plan_stop_filter: false records with the safety-filter port as it was before
    # rt/safety_filter.cpp planned the stop (fa817e4); the committed heads were recorded so
    # (for the smooth expert the two differ by < 2e-4 rad in the recorded states).
    ps = bool(cfg_data.get("plan_stop_filter", True))
    train = generate_episodes(spec, params, cfg_data["episodes"], cfg_data["steps"], horizon,
                              seed, ps)
    val = generate_episodes(spec, params, cfg_data["val_episodes"], cfg_data["steps"],
                            horizon, seed + 1_000_003, ps)
    return train, val
