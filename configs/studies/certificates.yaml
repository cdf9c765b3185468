# Stability certificates under growing model mismatch: pd_plus trained on the plant
# perturbed by 0, 0.5, 1 and 2 times the seed's relative parameter errors (stiffness
# +12.56 %, damping +8.17 %, inertia +11.31 %, potential +16.44 %; 0 is the exact plant),
# from the gain grid then 60 policy steps at eta 1e-2, evaluated on the TRUE plant over the
# 200 test states for 5 s, and certified (phbench.certify on torch float64, the run's
# defaults): xi, eps, eps_diss and the bound r against the measured errors, per plant and
# scale. One seed.
#   phbench sweep configs/studies/certificates.yaml
#   phbench certify results/certificates
#   phbench report results/certificates --by system,paradigm,perturbation.stiffness
name: certificates
experiment:
  kind: policy
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: pd_plus
    iters: 60
    eta: 1.0e-2
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  grid:
    base.system.name: [torsional, two_link]
  zip:
    - base.options.paradigm: [exact, perturbed, perturbed, perturbed]
      base.options.perturbation:
        - null
        - {stiffness: 0.0628, damping: 0.04085, inertia: 0.05655, potential: 0.0822}
        - {stiffness: 0.1256, damping: 0.0817, inertia: 0.1131, potential: 0.1644}
        - {stiffness: 0.2512, damping: 0.1634, inertia: 0.2262, potential: 0.3288}
  seeds: [0]
