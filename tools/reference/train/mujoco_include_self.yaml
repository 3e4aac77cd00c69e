# MuJoCo self-neighbour ablation (models/mujoco-pick-self): mujoco.yaml with the query in its
# own neighbour set (the seed report's implementation).
base: mujoco.yaml
train:
  geometry:
    exclude_self: false
