"""Reports from a sweep's result store: comparison tables and the paper's figures.

- ``data``: the store's tables, the grouping columns (``--by``) and the groups of runs;
- ``bootstrap``: seeded percentile confidence intervals over runs and episodes;
- ``tables``: the comparison table and its Markdown, LaTeX and CSV forms, ``report.md``;
- ``style``: figure sizes, fonts and the fixed colour of each controller;
- ``landscape``: controllers and plants rebuilt from a run's spec and stored parameters;
- ``figures`` and its ``*_figures`` modules: one function per figure kind.

See docs/reports.md.
"""
