# ablation w/o residual link: the heads see the temporal output only.
# Use with the quick setting: dtppo train --config configs/quick.yaml --config configs/ablations/no_residual_quick.yaml
run:
  dir: runs/no_residual_quick
model:
  residual: false
