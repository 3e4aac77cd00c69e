# Direct MSE baseline (models/sim-demo-mse): the same head, data, overlap-aware training and
# boundary terms; the loss is the plain masked suffix MSE of the proposal prediction (no
# proximal pass, no geometry).
base: demo.yaml
train:
  objective: mse
