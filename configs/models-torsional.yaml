# Does the pH structure of the learned model matter inside co-learning? (docs/models.md)
# Torsional swing-up, co-learned (paradigm learned, 3 outer iterations of 200 policy steps),
# each model class with each controller that applies to it: the structured pH model
# neural_ph with oes and with the neural policy, the Hamiltonian network hnn and the
# unstructured neural ODE neural_ode with the neural policy (oes needs a pH model); and as
# references, each controller trained on the exact plant for as many policy steps as the
# three phi-steps together (paradigm exact, iters 600; no learned model); 3 seeds, the same
# 200 test states on the true plant for every run (paired).
#   phbench sweep configs/models-torsional.yaml --results evidence
#   phbench report evidence/models-torsional --by model,controller
#   phbench report evidence/models-torsional --by controller --compare model=neural_ph,neural_ode
name: models-torsional
experiment:
  kind: colearn
base:
  system: {name: torsional}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: neural
    paradigm: learned
    eta: 0.01
    iters: 200
    test: 200
sweep:
  zip:
    - base.options.model: [neural_ph, neural_ph, hnn, neural_ode, neural_ph, neural_ph]
      base.options.controller: [oes, neural, neural, neural, oes, neural]
      base.options.paradigm: [learned, learned, learned, learned, exact, exact]
      base.options.iters: [200, 200, 200, 200, 600, 600]
  seeds: [0, 1, 2]
