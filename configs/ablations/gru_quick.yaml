# ablation: a GRU over the same 20-step window instead of the temporal transformer.
# Use with the quick setting: dtppo train --config configs/quick.yaml --config configs/ablations/gru_quick.yaml
run:
  dir: runs/gru_quick
model:
  encoder: gru_temporal
