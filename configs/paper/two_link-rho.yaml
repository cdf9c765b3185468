# Robustness to model mismatch (seed README, "Dissipation rate rho under model mismatch"):
# oes trained for the two-link swing-up on the PERTURBED plant (stiffness +12.56 %, damping
# +8.17 %, inertia +11.31 %, potential scale +16.44 %; lambda_diss = 2 as in the seed's
# study) and evaluated on the true plant, at six dissipation rates rho, plus one run with the
# dissipation regularizer switched off: 7 runs.
# Seed (success = |q_e(T)| < 0.05 rad): rho 1e-3 16.2 %, 1e-2 17.8 %, 3e-2 50.7 %,
# 0.1 48.5 %, 0.3 84.5 % (best; int u^2 dt 1301.2), 1 50.5 %.
# Here eta = 1e-3 (the seed's), batch 64, 3 seeds.
#   phbench sweep configs/paper/two_link-rho.yaml --results evidence
#   phbench report evidence/two_link-rho --by dissipation,rho
#   phbench plot evidence/two_link-rho --kind sensitivity
name: two_link-rho
experiment:
  kind: policy
base:
  system: {name: two_link}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: oes
    paradigm: perturbed
    eta: 1.0e-3
    checkpoints: 100
    lambda_diss: 2.0
    iters: 600
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  zip:
    - base.options.rho: [1.0e-3, 1.0e-2, 3.0e-2, 0.1, 0.3, 1.0, 0.3]
      base.options.dissipation: [true, true, true, true, true, true, false]
  seeds: [0, 1, 2]
