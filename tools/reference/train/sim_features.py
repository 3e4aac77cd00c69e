"""The `sim` feature source of docs/sim_features.md, in Python (the C++ side is
policy/worker/sim_features.cpp): the scene's current goal and the task id encoded
deterministically into VL tokens. Computed in float64, returned as float32."""
import numpy as np


def sim_tokens(goal, vl_dim, task_id=0, image_tokens=4, text_tokens=2):
    """Returns (tokens [S, vl_dim] float32, is_image [S] bool, valid [S] bool) for one goal
    (J joint positions, rad). S = image_tokens + text_tokens."""
    g = np.asarray(goal, dtype=np.float64)
    J = g.shape[0]
    S = image_tokens + text_tokens
    tok = np.empty((S, vl_dim), dtype=np.float64)
    i = np.arange(vl_dim, dtype=np.float64)
    j1 = np.arange(1, J + 1, dtype=np.float64)
    for t in range(image_tokens):
        n1 = t * vl_dim + i + 1.0  # n + 1
        u = np.sin(12.9898 * n1[:, None] + 78.233 * j1[None, :])  # [D, J]
        f = 0.5 + 1.5 * (0.5 + 0.5 * np.sin(4.1414 * n1))
        phi = 3.14159265 * np.sin(2.7183 * n1)
        tok[t] = np.cos(f * (u @ g) + phi)
    for t in range(text_tokens):
        tok[image_tokens + t] = np.sin(0.5 * (task_id + 1) * (i + 1) + 1.3 * (t + 1))
    is_image = np.arange(S) < image_tokens
    return tok.astype(np.float32), is_image, np.ones(S, dtype=bool)
