# The headline study at a laptop's scale: the torsional swing-up with 4 controllers x
# 2 backends x 2 paradigms (exact plant, co-learned model) x 3 seeds = 48 runs, at the
# settings of the archived configs (configs/paper/, the departures in docs/reproducing.md):
# batch 64 initial states per policy step, T = 3 s at dt = 0.02 s, eta = 1e-3 (the seed's),
# a NeuralPH of 2 hidden layers of 64 per network, 3 outer iterations; oes and the neural
# policy take 200 policy steps per phi-step (600 on the exact plant), the gain controllers
# (pd_plus, eb_pbc) their gain grid and 60 steps (180 on the exact plant); 200 test states
# over 5 s on the true plant. torch in float64, jax in float32. The paper's batch 512 and
# widths of 300: configs/paper-scale/swingup.yaml (a GPU or a cluster).
#   phbench sweep configs/swingup.yaml --workers 2
#   phbench report results/swingup --by controller,paradigm,backend.name
name: swingup
experiment:
  kind: colearn
base:
  system: {name: torsional}
  task: swingup
  backend: {name: torch, dtype: float64}
  options:
    controller: oes
    eta: 1.0e-3
    batch: 64
    horizon: 3.0
    test: 200
    eval_horizon: 5.0
sweep:
  zip:
    - base.options.controller: [oes, pd_plus, eb_pbc, neural, oes, pd_plus, eb_pbc, neural]
      base.options.paradigm: [learned, learned, learned, learned, exact, exact, exact, exact]
      base.options.iters: [200, 60, 60, 200, 600, 180, 180, 600]
    - base.backend.name: [torch, jax]
      base.backend.dtype: [float64, float32]
  seeds: [0, 1, 2]
