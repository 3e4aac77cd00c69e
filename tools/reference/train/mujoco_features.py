"""The `mujoco` feature source of docs/mujoco_features.md, in Python (the C++ side is
policy/features/mujoco_features.cpp): the cube's pose in the MuJoCo pick-and-place scene
(models/mujoco/pick_place.xml) encoded deterministically into VL tokens, with the cosine formula
of docs/sim_features.md applied to a fixed observation vector. Computed in float64, returned as
float32. numpy only (/usr/bin/python3).

    obs = mujoco_obs(cube_pos, cube_quat)         # 5 values, quantized
    tok, is_image, valid = mujoco_tokens(cube_pos, cube_quat, vl_dim)

`cube_pose` of a converted demonstration (tools/record/mcap_to_hdf5.py, obs/cube_pose) is
[x, y, z, qw, qx, qy, qz]: `mujoco_tokens(p[:3], p[3:], vl_dim)`."""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from sim_features import sim_tokens  # noqa: E402  (the same formula, docs/sim_features.md)

# The scene's constants (models/mujoco/pick_place.xml): the target site's centre on the table,
# the cube's centre height when it rests on the table top (table top z 0.4 + half size 0.02).
TARGET_XY = (0.45, -0.2)
REST_Z = 0.42
XY_SCALE = 0.2   # m: the cube starts 0.28..0.42 m from the target in y, within +-0.07 m in x
Z_SCALE = 0.1    # m: the expert lifts the cube about 0.1 m
QUANTUM = 4096.0  # the observation is rounded to 1/4096 (0.05 mm in x, y), see the doc
OBS_DIM = 5


def cube_yaw(quat):
    """Yaw (rad) of a w x y z quaternion: the rotation about the world z axis."""
    w, x, y, z = (float(v) for v in quat)
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def mujoco_obs(cube_pos, cube_quat):
    """The observation vector o (5 float64 values) of docs/mujoco_features.md."""
    p = [float(v) for v in cube_pos]
    yaw4 = 4.0 * cube_yaw(cube_quat)
    o = np.array([(p[0] - TARGET_XY[0]) / XY_SCALE,
                  (p[1] - TARGET_XY[1]) / XY_SCALE,
                  (p[2] - REST_Z) / Z_SCALE,
                  np.sin(yaw4),
                  np.cos(yaw4)], dtype=np.float64)
    # Round half to even, as C++ std::nearbyint in the default rounding mode.
    return np.round(o * QUANTUM) / QUANTUM


def encode_obs(o, vl_dim, task_id=0, image_tokens=4, text_tokens=2):
    """Tokens of an observation vector o: the formula of docs/sim_features.md with o in place
    of the goal. Returns (tokens [S, vl_dim] float32, is_image [S] bool, valid [S] bool)."""
    return sim_tokens(o, vl_dim, task_id, image_tokens, text_tokens)


def mujoco_tokens(cube_pos, cube_quat, vl_dim, image_tokens=4, text_tokens=2):
    """The `mujoco` source's tokens for one cube pose (task id 0)."""
    return encode_obs(mujoco_obs(cube_pos, cube_quat), vl_dim, 0, image_tokens, text_tokens)


def tokens_from_cube_pose(cube_pose, vl_dim, image_tokens=4, text_tokens=2):
    """Tokens for every row of an [T, 7] obs/cube_pose array: [T, S, vl_dim] float32."""
    cp = np.asarray(cube_pose, dtype=np.float64)
    return np.stack([mujoco_tokens(r[:3], r[3:7], vl_dim, image_tokens, text_tokens)[0]
                     for r in cp])
