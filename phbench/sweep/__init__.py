"""The sweep engine: a YAML config expands into resolved run specs that executors run and a
store keeps. What one run does is its experiment kind's (``phbench.experiments``: the
built-in ``simulate``, ``fit``, ``policy`` and ``colearn``, and any plugin's).

- ``config``: the pydantic models of a sweep file and its one-line errors;
- ``expand``: the grid, zip, random and seed axes -> resolved, hashed run specs;
- ``spec``: a run spec, its hash (the run id) and the ``RunOutcome`` a worker hands back;
- ``worker``: one run, isolated: a spec in, a row of ``runs`` and the kind's tables out;
- ``executors``: in-process, a local process pool, Dask distributed;
- ``locks``: the run locks (claims) that say which sweep process runs a run, when several
  share a results folder;
- ``store``: atomic Parquet tables per run, completion markers, resume, on ``files``,
  ``integrity`` (checksums) and ``compaction``; ``store_check`` verifies a store;
- ``provenance``: the code and machine a run was computed with;
- ``runner``: ties them together, reporting while it runs (``phbench.progress``);
  ``estimate`` times a sweep before it runs;
- ``backfill``: tables added to finished runs afterwards (``phbench certify``, ``robust``);
- ``reuse``: finished runs copied from other stores instead of computed (``--reuse``);
- ``suite``: the standard suite's manifest and task configs (``phbench leaderboard``).

See docs/sweep.md.
"""
