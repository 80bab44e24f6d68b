# MAPPO-style baseline: an MLP encoder over the concatenated self + neighbour features, no attention, no temporal module.
# Use with the quick setting: dtppo train --config configs/quick.yaml --config configs/ablations/mappo_quick.yaml
run:
  dir: runs/mappo_quick
model:
  encoder: mlp
