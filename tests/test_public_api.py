"""The public plugin API: ``phbench`` itself, light to import, and the only phbench module
the code ``phbench new-plugin`` writes imports (the built-in plugins and the example package
are held to it by the import contract, ``lint-imports``)."""

from __future__ import annotations

import ast
import subprocess
import sys

import pytest

import phbench
from phbench.cli.templates import KINDS, skeleton


def test_every_public_name_resolves() -> None:
    missing = [name for name in phbench.__all__ if not hasattr(phbench, name)]
    assert missing == []


def test_importing_the_api_loads_no_array_library() -> None:
    code = (
        "import sys, phbench; "
        "print(' '.join(m for m in ('torch', 'jax', 'pandas', 'matplotlib') if m in sys.modules))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ""


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_the_template_imports_only_the_public_api(kind: str) -> None:
    for path, text in skeleton("rotor", kind).items():
        if not path.endswith(".py"):
            continue
        modules = {
            node.module if isinstance(node, ast.ImportFrom) else alias.name
            for node in ast.walk(ast.parse(text))
            if isinstance(node, ast.Import | ast.ImportFrom)
            for alias in node.names
        }
        private = sorted(m for m in modules if m and m.startswith("phbench."))
        assert private == [], f"{path} imports {private}"
