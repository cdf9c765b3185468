# The model-class study's hypotheses, each checked against the archive by `phbench docs`
# (block `claims evidence/models-claims.yaml` in docs/models.md; format:
# phbench.report.claims). The seed co-learns only its pH model, so `seed` says where each
# expectation comes from; `reproduced` reads "the hypothesis holds at 95 %". Every pair of
# model classes under the neural policy, and the two controllers on the learned pH model,
# on all three metrics (none picked after the runs).
- claim: "Torsional swing-up, neural policy: the pH model (neural_ph) gives a higher success rate than the unstructured neural ODE"
  seed: "hypothesis: structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=neural_ph,neural_ode
  where: {controller: neural, paradigm: learned}
  metric: success_rate
  expect: better
- claim: "Torsional swing-up, neural policy: the pH model (neural_ph) spends less effort than the unstructured neural ODE"
  seed: "hypothesis: structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=neural_ph,neural_ode
  where: {controller: neural, paradigm: learned}
  metric: effort_u2
  expect: better
- claim: "Torsional swing-up, neural policy: the pH model (neural_ph) reaches a smaller terminal error than the unstructured neural ODE"
  seed: "hypothesis: structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=neural_ph,neural_ode
  where: {controller: neural, paradigm: learned}
  metric: terminal_error
  expect: better
- claim: "Torsional swing-up, neural policy: the Hamiltonian network (hnn) gives a higher success rate than the neural ODE"
  seed: "hypothesis: energy structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=hnn,neural_ode
  where: {controller: neural, paradigm: learned}
  metric: success_rate
  expect: better
- claim: "Torsional swing-up, neural policy: the Hamiltonian network (hnn) spends less effort than the neural ODE"
  seed: "hypothesis: energy structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=hnn,neural_ode
  where: {controller: neural, paradigm: learned}
  metric: effort_u2
  expect: better
- claim: "Torsional swing-up, neural policy: the Hamiltonian network (hnn) reaches a smaller terminal error than the neural ODE"
  seed: "hypothesis: energy structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=hnn,neural_ode
  where: {controller: neural, paradigm: learned}
  metric: terminal_error
  expect: better
- claim: "Torsional swing-up, neural policy: the pH model gives a higher success rate than the Hamiltonian network"
  seed: "hypothesis: the damping and input structure help (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=neural_ph,hnn
  where: {controller: neural, paradigm: learned}
  metric: success_rate
  expect: better
- claim: "Torsional swing-up, neural policy: the pH model spends less effort than the Hamiltonian network"
  seed: "hypothesis: the damping and input structure help (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=neural_ph,hnn
  where: {controller: neural, paradigm: learned}
  metric: effort_u2
  expect: better
- claim: "Torsional swing-up, neural policy: the pH model reaches a smaller terminal error than the Hamiltonian network"
  seed: "hypothesis: the damping and input structure help (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: model=neural_ph,hnn
  where: {controller: neural, paradigm: learned}
  metric: terminal_error
  expect: better
- claim: "Torsional swing-up, on the learned pH model: OES gives a higher success rate than the neural policy"
  seed: "hypothesis: the controller's energy-shaping structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: controller=oes,neural
  where: {model: neural_ph, paradigm: learned}
  metric: success_rate
  expect: better
- claim: "Torsional swing-up, on the learned pH model: OES spends less effort than the neural policy"
  seed: "hypothesis: the controller's energy-shaping structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: controller=oes,neural
  where: {model: neural_ph, paradigm: learned}
  metric: effort_u2
  expect: better
- claim: "Torsional swing-up, on the learned pH model: OES reaches a smaller terminal error than the neural policy"
  seed: "hypothesis: the controller's energy-shaping structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-torsional
  compare: controller=oes,neural
  where: {model: neural_ph, paradigm: learned}
  metric: terminal_error
  expect: better
- claim: "Two-link swing-up, neural policy: the pH model (neural_ph) gives a higher success rate than the unstructured neural ODE"
  seed: "hypothesis: structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=neural_ph,neural_ode
  where: {controller: neural}
  metric: success_rate
  expect: better
- claim: "Two-link swing-up, neural policy: the pH model (neural_ph) spends less effort than the unstructured neural ODE"
  seed: "hypothesis: structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=neural_ph,neural_ode
  where: {controller: neural}
  metric: effort_u2
  expect: better
- claim: "Two-link swing-up, neural policy: the pH model (neural_ph) reaches a smaller terminal error than the unstructured neural ODE"
  seed: "hypothesis: structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=neural_ph,neural_ode
  where: {controller: neural}
  metric: terminal_error
  expect: better
- claim: "Two-link swing-up, neural policy: the Hamiltonian network (hnn) gives a higher success rate than the neural ODE"
  seed: "hypothesis: energy structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=hnn,neural_ode
  where: {controller: neural}
  metric: success_rate
  expect: better
- claim: "Two-link swing-up, neural policy: the Hamiltonian network (hnn) spends less effort than the neural ODE"
  seed: "hypothesis: energy structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=hnn,neural_ode
  where: {controller: neural}
  metric: effort_u2
  expect: better
- claim: "Two-link swing-up, neural policy: the Hamiltonian network (hnn) reaches a smaller terminal error than the neural ODE"
  seed: "hypothesis: energy structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=hnn,neural_ode
  where: {controller: neural}
  metric: terminal_error
  expect: better
- claim: "Two-link swing-up, neural policy: the pH model gives a higher success rate than the Hamiltonian network"
  seed: "hypothesis: the damping and input structure help (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=neural_ph,hnn
  where: {controller: neural}
  metric: success_rate
  expect: better
- claim: "Two-link swing-up, neural policy: the pH model spends less effort than the Hamiltonian network"
  seed: "hypothesis: the damping and input structure help (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=neural_ph,hnn
  where: {controller: neural}
  metric: effort_u2
  expect: better
- claim: "Two-link swing-up, neural policy: the pH model reaches a smaller terminal error than the Hamiltonian network"
  seed: "hypothesis: the damping and input structure help (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: model=neural_ph,hnn
  where: {controller: neural}
  metric: terminal_error
  expect: better
- claim: "Two-link swing-up, on the learned pH model: OES gives a higher success rate than the neural policy"
  seed: "hypothesis: the controller's energy-shaping structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: controller=oes,neural
  where: {model: neural_ph}
  metric: success_rate
  expect: better
- claim: "Two-link swing-up, on the learned pH model: OES spends less effort than the neural policy"
  seed: "hypothesis: the controller's energy-shaping structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: controller=oes,neural
  where: {model: neural_ph}
  metric: effort_u2
  expect: better
- claim: "Two-link swing-up, on the learned pH model: OES reaches a smaller terminal error than the neural policy"
  seed: "hypothesis: the controller's energy-shaping structure helps (not studied in the seed)"
  kind: compare
  folder: evidence/models-two_link
  compare: controller=oes,neural
  where: {model: neural_ph}
  metric: terminal_error
  expect: better
