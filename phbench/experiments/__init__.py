"""Experiment kinds: what one run does, and the tables it leaves.

- ``base``: what a kind is (``ExperimentOptions``, ``ExperimentResult``, ``ExperimentKind``,
  the ``experiment`` decorator), the registry's kinds (``get_kind``) and ``resolve``, the
  system, task and backend of a run spec, which every kind starts from;
- ``simulate``, ``fit``, ``policy``, ``colearn``: the built-in kinds, each its options model
  and its run, registered through entry points of the group ``phbench`` like any plugin;
- ``figure_data``: the tables the report figures read, saved by ``policy`` and ``colearn``;
- ``stored_runs``: a finished ``policy`` or ``colearn`` run rebuilt from its stored spec and
  parameters, and the tables computed from it afterwards (its certificate, its policy over
  drawn plants).

The sweep engine (``phbench.sweep``) expands a config into run specs and runs them; the
single-run commands (``phbench.cli.single_run``), the contract kit (``phbench.testing``),
``phbench certify`` and ``phbench robust`` use the kinds too. See docs/sweep.md.
"""
