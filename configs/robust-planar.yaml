# Robust training on the seed's planar plants (mass, length and input gain ~ U(0, 2)): an oes
# policy trained on the nominal plant against one trained over the distribution (domain
# randomisation, randomize: true: each training state of a step on its own drawn plant, u
# still computed from the nominal model), both scored over the same 1,000 drawn plants
# (robust_episodes; the fixed seed PLANTS_SEED), 3 training seeds; the certificate is off
# (it certifies the nominal plant only).
#   phbench sweep configs/robust-planar.yaml
#   phbench report results/robust-planar --plants drawn --compare randomize=True,False
#   phbench plot results/robust-planar --kind robustness
name: robust-planar
experiment:
  kind: policy
base:
  system: {name: planar}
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
    robust_plants: 1000
    certificate: false
sweep:
  grid:
    base.options.randomize: [false, true]
  seeds: [0, 1, 2]
