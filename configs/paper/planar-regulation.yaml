# Planar pendulum regulation to z* = (0, 0) (paper Fig. "State-Regulation by Optimal EB-PBC"):
# oes co-learned with a NeuralPH model, the pendulum's mass, length and input gain drawn per
# seed from U(0, 2) (`parameters: sample`), D = 0, evaluated on the true plant over 200 test
# states from U([-2 pi, 2 pi] x [-pi, pi]) for 5 s: 5 seeds (each its own plant draw). The seed shows phase portraits
# only (every trajectory regulated to the origin), no numbers.
#   phbench sweep configs/paper/planar-regulation.yaml --results evidence
#   phbench report evidence/planar-regulation --by seed
#   phbench plot evidence/planar-regulation --kind phase,model_fit,convergence
name: planar-regulation
experiment:
  kind: colearn
base:
  system: {name: planar, parameters: sample}
  task: regulation
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    eta: 1.0e-3
    iters: 200
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
    checkpoints: 50
sweep:
  seeds: [0, 1, 2, 3, 4]
