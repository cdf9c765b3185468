"""The plugin contract kit: physics and interface checks for any registered plugin.

One kit, three ways to run it:

- pytest: the line ``pytest_plugins = ["phbench.testing.plugin"]`` in a package's
  ``tests/conftest.py`` adds one test per case, e.g. ``test_closed_loop[duffing-oes-jax]``,
  over the plugins of that package (``phbench.testing.plugin``);
- the command line: ``phbench check-plugin NAME`` prints a pass/fail table;
- Python: ``matrix = matrix_registry(registry, {"duffing"})`` (the built-ins and duffing's
  own package), then ``[run_case(case, matrix) for case in contract_cases(matrix,
  {"duffing"})]``.

The checks are listed in ``CHECKS`` and documented in ``docs/plugins.md``; their physics
lives in ``phbench.testing.system_checks``, ``phbench.testing.controller_checks`` and
``phbench.testing.model_checks`` (learned-model plugins), the one-run sweep of ``sweep_run``
in ``phbench.testing.sweep_run``.
"""

from phbench.testing.cases import (
    CHECKS,
    Case,
    CheckResult,
    contract_cases,
    execute,
    matrix_registry,
    run_case,
)
from phbench.testing.failures import ContractError, NotApplicableError, NotRunError

__all__ = [
    "CHECKS",
    "Case",
    "CheckResult",
    "ContractError",
    "NotApplicableError",
    "NotRunError",
    "contract_cases",
    "execute",
    "matrix_registry",
    "run_case",
]
