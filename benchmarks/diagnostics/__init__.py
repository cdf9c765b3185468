"""Diagnostics: measurements of one run or one step, recorded with ``benchmarks.harness``,
each run as ``python -m benchmarks.diagnostics.NAME``; the suite runs none of them."""
