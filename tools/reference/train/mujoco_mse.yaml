# MuJoCo MSE baseline (models/mujoco-pick-mse): mujoco.yaml with the plain masked suffix MSE.
base: mujoco.yaml
train:
  objective: mse
