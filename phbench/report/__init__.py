"""Reports from a sweep's result store: comparison tables and the paper's figures.

- ``data``: the store's tables, the grouping columns (``--by``) and the groups of runs;
- ``bootstrap``: seeded percentile confidence intervals over runs and episodes;
- ``tables``: the comparison table and its Markdown and LaTeX forms;
- ``document``: the files of ``phbench report`` (tables, ``report.md``), its certificate
  section from ``certificate_section``;
- ``style``: figure sizes, fonts and the fixed colour of each controller;
- ``landscape``: controllers and plants rebuilt from a run's spec and stored parameters;
- ``context``: what each figure function gets and returns;
- ``figures``: the figure kinds of ``phbench plot`` and the driver; the functions live in
  ``control_figures``, ``result_figures`` and ``model_figures``;
- ``html_page``: a self-contained HTML page of tables and figures (Jinja2); ``html_report``
  the page of ``phbench report --html``, ``screenshot`` its check in headless Chromium;
- ``leaderboard``: the standard suite's scores (normalised score, IQM, probability of
  improvement, performance profile, stratified bootstrap); ``leaderboard_document`` its
  runs and Markdown, ``leaderboard_page`` its HTML page.

See docs/reports.md.
"""
