# MuJoCo pick-and-place head (models/mujoco-pick): IDP objective, geometry weighting with the
# query excluded from its own neighbour set and a running reference variance, overlap-aware
# training, residual dropout 0.1 (the seed's). Trained on demonstrations recorded through
# driftd (docs/training.md "MuJoCo"). Sizes chosen so that 9 runs (3 objectives x 3 seeds)
# finish on two shared cores within about half an hour (tools/research/train_heads.sh).
seed: 0
threads: 1
robot_config: config/mujoco-pick.yaml   # the velocity / acceleration limits of the checks
dtype: F32
init: {pos_emb: smooth}     # row embeddings start as a cosine basis over the chunk (train.py
                            # smooth_pos_emb): N(0, 1) rows give jittery chunks, see
                            # docs/training.md "MuJoCo"

features: {source: mujoco, image_tokens: 4, text_tokens: 2}   # docs/mujoco_features.md

data:
  source: hdf5
  path: data/mujoco_demos/demos.hdf5
  val_fraction: 0.1         # held-out demos (by demo, the same split for every seed)
  split_seed: 0
  only_successful: true

model:
  n_blocks: 2
  d_model: 64
  n_heads: 4
  ffn_dim: 128
  horizon: 40
  max_state_dim: 7
  max_action_dim: 7
  vl_dim: 32
  n_embodiments: 1
  state_hidden: 64
  decoder_hidden: 64
  prefix_conditioning: true
  dropout: 0.1              # attention / FFN residual branches, training only

train:
  objective: idp
  steps: 6000              # an upper bound: train_heads.sh runs stop at MAX_WALL_S
  lr_wall_schedule: true    # with max_wall_s the cosine ends at the deadline (train.py lr_at)
  batch: 32
  lr: 3.0e-3
  warmup_steps: 100
  lr_min_frac: 0.02
  ema: 0.999
  weight_decay: 0.0
  grad_clip: 1.0
  log_every: 50
  checkpoint_every: 500
  t_star: 0.9
  lambda_prox: 81.0
  geometry:
    enabled: true
    exclude_self: true
    reference: running
    running_momentum: 0.99
    temperature: 1.0
    eps: 1.0e-6
    m_max: null
    # Coordinates whose reference variance is at most this (normalized units) are left out of
    # the geometry (losses.geometry_excess): wrist_2 stays within 1 mrad in the demonstrations
    # (its chunk coordinates have variance <= 0.0096 after min_max; every other joint's >= 0.06),
    # and left in, its precision swamped the means the precision scales are divided by.
    min_ref_var: 0.01
  overlap:
    enabled: true
    p_zero: 0.2
    perturb_prob: 0.5
    sigma: 0.02
    clip: 0.05
    model_prefix_prob: 0.0
  boundary: {action: 1.0, velocity: 0.1, accel: 0.0}
  # Suffix smoothness (losses.smoothness_terms, our addition): the chunk's row-to-row
  # velocity and acceleration against the expert's, so that the safety filter's limits
  # (config/mujoco-pick.yaml) are rarely reached.
  smoothness: {velocity: 1.0, accel: 20.0}
