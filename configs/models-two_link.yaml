# Does the pH structure of the learned model matter inside co-learning? (docs/models.md)
# Two-link swing-up, co-learned at the settings of configs/paper/two_link-paradigms.yaml,
# each model class with each controller that applies to it: the structured pH model
# neural_ph with oes and with the neural policy, the Hamiltonian network hnn and the
# unstructured neural ODE neural_ode with the neural policy (oes needs a pH model); 3 seeds,
# the same 200 test states on the true plant for every run (paired).
#   phbench sweep configs/models-two_link.yaml --results evidence
#   phbench report evidence/models-two_link --by model,controller
#   phbench report evidence/models-two_link --by controller --compare model=neural_ph,neural_ode
name: models-two_link
experiment:
  kind: colearn
base:
  system: {name: two_link}
  task: swingup
  backend: {name: jax, dtype: float32}
  options:
    controller: neural
    paradigm: learned
    eta: 1.0e-3
    checkpoints: 100
    batch: 64
    horizon: 3.0
    eval_horizon: 5.0
    warmup_states: 128
    model_hidden: 128
    warmup_epochs: 60
    iters: 300
    test: 200
sweep:
  zip:
    - base.options.model: [neural_ph, neural_ph, hnn, neural_ode]
      base.options.controller: [oes, neural, neural, neural]
  seeds: [0, 1, 2]
