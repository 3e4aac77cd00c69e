# Ablation (models/sim-demo-self): as demo.yaml, but the query is included in its own
# neighbour set, as in the seed report's implementation.
base: demo.yaml
train:
  geometry:
    exclude_self: false
