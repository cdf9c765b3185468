"""The files every plugin skeleton shares: the package metadata, the kit hookup, the README.

Placeholders: ``$name`` (the plugin name), ``$kind`` (system, controller, backend or model),
``$dist`` (the distribution ``phbench-NAME``) and ``$module`` (the module ``phbench_NAME``).
"""

from __future__ import annotations

from string import Template

PYPROJECT = Template("""\
[build-system]
requires = ["setuptools>=64"]
build-backend = "setuptools.build_meta"

[project]
name = "$dist"
version = "0.1.0"
description = "A phbench $kind plugin: $name"
requires-python = ">=3.11"
dependencies = ["phbench"]

# phbench finds the plugin through this entry point: name = module.
[project.entry-points.phbench]
$name = "$module"

[tool.setuptools]
py-modules = ["$module"]

[tool.pytest.ini_options]
testpaths = ["tests"]
""")

CONFTEST = """\
# The phbench contract kit: one test per check and case, over this package's plugins.
pytest_plugins = ["phbench.testing.plugin"]
"""

README = Template("""\
# $dist

A phbench $kind plugin: `$name` (module `$module.py`).

    pip install -e .               # registers the entry point
    phbench list                   # shows: $kind  $name  $dist ...
    phbench check-plugin $name     # the contract kit: a pass/fail table
    pytest                         # the same kit, one test per case, and tests/test_$name.py
    phbench sweep sweep.yaml --workers 1
""")
