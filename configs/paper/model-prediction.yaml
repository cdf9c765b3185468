# Learned pH models predict beyond their training horizon (paper Section 5, "Learning pH
# models", figures of predicted trajectories; no numbers): a NeuralPH at the seed's widths
# (M^-1 300-300-300, V 50-50, g 400-400) fitted to step-excited data (512 initial states x
# the 5 step inputs of 0.15 s, the seed's data), then rolled out unforced for 3 s (20x the
# training horizon) from 512 fixed test states beside the true plant: Err(t) per seed.
# 5 seeds per plant (each its own data, initialisation, split and minibatches).
#   phbench sweep configs/paper/model-prediction.yaml --results evidence
#   phbench report evidence/model-prediction --by system.name
name: model-prediction
experiment:
  kind: fit
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    trajectories: 512
    epochs: 80
    patience: 30
    eval_states: 512
    eval_horizon: 3.0
sweep:
  grid:
    base.system.name: [torsional, planar]
  seeds: [0, 1, 2, 3, 4]
