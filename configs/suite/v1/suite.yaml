# phbench's standard suite, version 1: the tasks every controller is scored on
# (`phbench leaderboard`; the protocol: docs/leaderboard.md). A change of any task's
# settings, seeds or test states is a new suite version in a new folder: results of
# different versions are never mixed (each run id encodes its whole spec).
suite: 1
baselines: [oes, pd_plus, eb_pbc, neural]
tasks:
  - {config: torsional-swingup.yaml, title: Torsional pendulum swing-up}
  - {config: planar-swingup.yaml, title: Planar pendulum swing-up}
  - {config: planar-regulation.yaml, title: Planar pendulum regulation over drawn parameters}
  - {config: two_link-swingup.yaml, title: Two-link elastic pendulum swing-up}
