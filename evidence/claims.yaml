# The seed's claims, each checked against the archive by `phbench docs` (block
# `claims evidence/claims.yaml` in docs/reproducing.md; format: phbench.report.claims).
- claim: "Torsional swing-up, eta 1e-3: OES spends less effort (∫u² dt) than PD+"
  seed: "4.03 vs 7.10 mean effort (ratio 0.57)"
  kind: compare
  folder: evidence/torsional-oes-pd
  compare: controller=oes,pd_plus
  where: {eta: 1.0e-3}
  metric: effort_u2
  expect: better
- claim: "Torsional swing-up, eta 1e-2 (ours): OES spends less effort than PD+"
  seed: "(the seed trains at eta 1e-3 only)"
  kind: compare
  folder: evidence/torsional-oes-pd
  compare: controller=oes,pd_plus
  where: {eta: 1.0e-2}
  metric: effort_u2
  expect: better
- claim: "Torsional swing-up, eta 1e-3: OES has a slightly larger terminal error than PD+"
  seed: "slightly larger"
  kind: compare
  folder: evidence/torsional-oes-pd
  compare: controller=oes,pd_plus
  where: {eta: 1.0e-3}
  metric: terminal_error
  expect: worse
- claim: "Two-link swing-up: OES spends less effort than the gain-optimized EB-PBC"
  seed: "-31 % (later revision), -24 % (LaTeX)"
  kind: compare
  folder: evidence/two_link-oes-ebpbc
  compare: controller=oes,eb_pbc
  metric: effort_u2
  expect: better
- claim: "Two-link swing-up: OES has a larger terminal error than EB-PBC"
  seed: "2.83e-2 vs 3.72e-3"
  kind: compare
  folder: evidence/two_link-oes-ebpbc
  compare: controller=oes,eb_pbc
  metric: terminal_error
  expect: worse
- claim: "Damping ablation: the time-varying K*(t, z) spends less effort than K*(z)"
  seed: "1178 vs 1246"
  kind: compare
  folder: evidence/two_link-damping
  compare: damping=tz,z
  metric: effort_u2
  expect: better
- claim: "Damping ablation: K*(z) spends less effort than a constant K"
  seed: "1246 vs 1302"
  kind: compare
  folder: evidence/two_link-damping
  compare: damping=z,constant
  metric: effort_u2
  expect: better
- claim: "Damping ablation: K*(t, z) has a smaller terminal error than K*(z)"
  seed: "1.93e-4 vs 5.67e-4"
  kind: compare
  folder: evidence/two_link-damping
  compare: damping=tz,z
  metric: terminal_error
  expect: better
- claim: "Damping ablation: K*(z) has a smaller terminal error than a constant K"
  seed: "5.67e-4 vs 1.17e-3"
  kind: compare
  folder: evidence/two_link-damping
  compare: damping=z,constant
  metric: terminal_error
  expect: better
- claim: "Model mismatch: rho = 0.3 gives the highest success on the true plant"
  seed: "84.5 % at rho 0.3 (16-51 % elsewhere)"
  kind: best
  folder: evidence/two_link-rho
  column: rho
  where: {dissipation: true}
  expect: 0.3
- claim: "Paradigms, exact plant: OES spends less effort than EB-PBC"
  seed: "1008.33 vs 1617.38"
  kind: compare
  folder: evidence/two_link-paradigms
  compare: controller=oes,eb_pbc
  where: {paradigm: exact}
  metric: effort_u2
  expect: better
- claim: "Paradigms, exact plant: OES has a larger terminal error than EB-PBC"
  seed: "6.4036e-2 vs 1.6089e-2"
  kind: compare
  folder: evidence/two_link-paradigms
  compare: controller=oes,eb_pbc
  where: {paradigm: exact}
  metric: terminal_error
  expect: worse
- claim: "Paradigms, co-learned: OES spends less effort than EB-PBC"
  seed: "1134.07 vs 1711.39"
  kind: compare
  folder: evidence/two_link-paradigms
  compare: controller=oes,eb_pbc
  where: {paradigm: learned}
  metric: effort_u2
  expect: better
- claim: "Paradigms, co-learned: OES has a larger terminal error than EB-PBC"
  seed: "1.1773e-1 vs 1.4147e-2"
  kind: compare
  folder: evidence/two_link-paradigms
  compare: controller=oes,eb_pbc
  where: {paradigm: learned}
  metric: terminal_error
  expect: worse
- claim: "Paradigms: co-learned OES spends more effort than OES on the exact plant"
  seed: "1134.07 vs 1008.33 (+12.5 %)"
  kind: compare
  folder: evidence/two_link-paradigms
  compare: paradigm=learned,exact
  where: {controller: oes}
  metric: effort_u2
  expect: worse
- claim: "Learned pH models predict beyond the 0.15 s training horizon (torsional: Err(3 s) < 0.05)"
  seed: "qualitative (figures)"
  kind: below
  folder: evidence/model-prediction
  where: {system.name: torsional}
  metric: err_final
  level: 0.05
- claim: "Learned pH models predict beyond the 0.15 s training horizon (planar: Err(3 s) < 0.05)"
  seed: "qualitative (figures)"
  kind: below
  folder: evidence/model-prediction
  where: {system.name: planar}
  metric: err_final
  level: 0.05
- claim: "Planar regulation over parameters ~ U(0, 2): every trajectory regulated to the origin"
  seed: "every trajectory (phase portraits)"
  kind: success
  folder: evidence/planar-regulation
  at_least: 0.95
- claim: "Planar swing-up: every trajectory swung up to (±pi, 0)"
  seed: "every trajectory (phase portraits)"
  kind: success
  folder: evidence/planar-swingup
  at_least: 0.95
