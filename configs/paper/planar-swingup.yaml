# Planar pendulum swing-up to (pi, 0) (paper Figs. "Swing-up Optimal EB-PBC" and "Energy
# Shaping for Swing-up"): oes co-learned with a NeuralPH model, evaluated on the true plant
# over 200 test states for 5 s: 10 seeds (the seed reliability needs them). The seed shows
# the phase portraits and the learned added potential V* placing the minimum of V + V* at
# +-pi, no numbers.
#   phbench sweep configs/paper/planar-swingup.yaml --results evidence
#   phbench plot evidence/planar-swingup --kind phase,potential,convergence
name: planar-swingup
experiment:
  kind: colearn
base:
  system: {name: planar}
  task: swingup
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
  seeds: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
