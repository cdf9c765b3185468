"""Sweeps: a YAML config expands into resolved run specs that executors run and a store keeps.

- ``config``: the pydantic models of a sweep file and its one-line errors;
- ``expand``: the grid, zip, random and seed axes -> resolved, hashed run specs;
- ``experiments``: the registry of experiment kinds (``simulate`` built in);
- ``worker``: one run, isolated: a spec in, a row of ``runs`` and the kind's tables out;
- ``executors``: in-process, a local process pool, Dask distributed;
- ``store``: atomic Parquet tables per run, completion markers, resume;
- ``runner``: ties them together; ``progress`` reports while it runs.

See docs/sweep.md.
"""
