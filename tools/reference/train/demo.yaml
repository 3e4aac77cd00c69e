# Shipped demo head (models/sim-demo): IDP objective, geometry weighting with the query
# excluded from its own neighbour set and a dataset-level (running) reference variance,
# overlap-aware training. See docs/training.md.
seed: 0
threads: 1                  # torch intra-op threads (results are reproducible per count)
robot_config: config/sim.yaml
dtype: F32

scene:                      # also written to <out>/scene.yaml for policy.builtin.scene
  goals:
    - [0.8, -0.2, 0.6, -0.9, 0.5, 0.3]
    - [0.2, 0.4, 1.4, -0.2, -0.6, -0.5]
    - [-0.7, -0.1, 0.5, 0.4, 0.3, 0.6]
    - [0.0, -0.5, 1.0, -0.5, 0.0, 0.0]   # = hal.sim.initial_position of config/sim.yaml
  goal_tolerance: 0.05
  goal_hold_s: 0.3
  task_id: 0
  route_offset: 0.4         # detour of the two via-point routes at the midpoint, rad
  speed_fraction: 0.5
  min_duration_s: 1.0
  keepout_radius: 0.2
  start_noise: 0.05

features: {image_tokens: 4, text_tokens: 2}

data:
  episodes: 64
  steps: 800                # 16 s per episode at 50 Hz
  val_episodes: 4
  goal_hold_s: 0.8          # hold time of the scene that records the demonstrations (the
                            # deployed scene keeps 0.3 s): more samples at rest on the goal
  plan_stop_filter: false   # recorded with the simulator's safety-filter port before it
                            # planned the stop like rt/ since fa817e4 (states differ < 2e-4
                            # rad); the evaluation uses the current filter

model:
  n_blocks: 4
  d_model: 128
  n_heads: 4
  ffn_dim: 256
  horizon: 40
  max_state_dim: 6
  max_action_dim: 6
  vl_dim: 64
  n_embodiments: 1
  state_hidden: 128
  decoder_hidden: 128
  prefix_conditioning: true

train:
  objective: idp            # idp | mse
  steps: 4000
  batch: 32
  lr: 1.5e-3
  warmup_steps: 100
  lr_min_frac: 0.02         # cosine decay to 2 % of the peak
  ema: 0.999                # EMA of the weights: validated and exported
  weight_decay: 0.0
  grad_clip: 1.0
  log_every: 50
  checkpoint_every: 1000    # intermediate export into --out (overwritten at the end)
  t_star: 0.9
  lambda_prox: 81.0
  geometry:
    enabled: true
    exclude_self: true      # the IDP equation (j != i); the seed's code included the query
    reference: running      # running (dataset-level) | minibatch (the seed's choice)
    running_momentum: 0.99
    temperature: 1.0
    eps: 1.0e-6
    m_max: null             # optional cap on m (none in the seed)
  overlap:
    enabled: true
    p_zero: 0.2
    perturb_prob: 0.5
    sigma: 0.02
    clip: 0.05
    model_prefix_prob: 0.0  # option: prefixes from the model's own earlier proposal
  boundary: {action: 1.0, velocity: 0.1, accel: 0.0}
