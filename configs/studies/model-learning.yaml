# Learning structured pH models from step-excited data, single runs: the one-link plants
# (torsional, planar) on JAX and on torch, the two-link pendulum on JAX (512 initial states
# x its 25 step inputs, fewer epochs), and the torsional model without the learned joint
# spring (`spring: false`). A NeuralPH at the seed's widths (M^-1 300-300-300, V 50-50,
# g 400-400) fitted to 512 initial states x every step input of 0.15 s (derivative loss,
# Adam lr 1e-3 cosine), then rolled out unforced for 3 s from 512 fixed test states beside
# the true plant. One seed: a record of one fit per setting, not a comparison over seeds
# (configs/paper/model-prediction.yaml has 5 seeds per one-link plant).
#   phbench sweep configs/studies/model-learning.yaml
#   phbench report results/model-learning --by system,backend,spring
#   phbench summary results/model-learning --csv results/model-learning/csv
name: model-learning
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
  zip:
    - base.system.name: [torsional, planar, torsional, planar, two_link, torsional]
      base.backend.name: [jax, jax, torch, torch, jax, jax]
      base.options.epochs: [80, 80, 80, 80, 40, 80]
      base.options.patience: [30, 30, 30, 30, 20, 30]
      base.options.spring: [true, true, true, true, true, false]
  seeds: [0]
