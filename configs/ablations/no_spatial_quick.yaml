# ablation w/o spatial transformer: one linear layer over the concatenated agent features, then the temporal transformer.
# Use with the quick setting: dtppo train --config configs/quick.yaml --config configs/ablations/no_spatial_quick.yaml
run:
  dir: runs/no_spatial_quick
model:
  encoder: no_spatial
