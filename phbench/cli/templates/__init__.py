"""The skeletons of plugin packages, written by ``phbench new-plugin NAME --kind KIND``.

``skeleton("rotor", "system")`` gives the files of an installable package ``phbench-rotor``:
its module ``phbench_rotor.py`` holding a working plugin of the kind (a damped mass on a
spring, ``phbench.cli.templates.system``; a passive gain controller,
``phbench.cli.templates.controller``; a backend delegating to the built-in torch backend,
``phbench.cli.templates.backend``; a small learned pH model, ``phbench.cli.templates.model``),
its entry point in the ``phbench`` group, a sweep config,
and tests: the one-line hookup of the contract kit in ``tests/conftest.py`` and a test of
the plugin's own behaviour. Every module imports phbench only as ``phbench``.
"""

from __future__ import annotations

import re
from pathlib import Path
from types import ModuleType

from phbench.cli.templates import backend, common, controller, model, system
from phbench.errors import PhbenchError

NAME_PATTERN = re.compile(r"^[a-z][a-z0-9_]*$")

#: kind -> the module with its ``MODULE``, ``TEST`` and ``SWEEP`` templates
KINDS: dict[str, ModuleType] = {
    "system": system,
    "controller": controller,
    "backend": backend,
    "model": model,
}


def class_name(name: str) -> str:
    """``my_plant`` -> ``MyPlant``."""
    return "".join(part.capitalize() for part in name.split("_") if part)


def skeleton(name: str, kind: str = "system") -> dict[str, str]:
    """Relative path -> text of every file of the package ``phbench-<name>`` of ``kind``."""
    if not NAME_PATTERN.match(name):
        raise PhbenchError(
            f"plugin name {name!r} must be lower case letters, digits and _ , starting "
            "with a letter (it becomes a module name and a config value)"
        )
    if kind not in KINDS:
        raise PhbenchError(f"plugin kind must be one of {', '.join(KINDS)}, got {kind!r}")
    templates = KINDS[kind]
    values = {
        "name": name,
        "kind": kind,
        "cls": class_name(name),
        "dist": f"phbench-{name.replace('_', '-')}",
        "module": f"phbench_{name}",
    }
    return {
        "pyproject.toml": common.PYPROJECT.substitute(values),
        f"{values['module']}.py": templates.MODULE.substitute(values),
        "tests/conftest.py": common.CONFTEST,
        f"tests/test_{name}.py": templates.TEST.substitute(values),
        "sweep.yaml": templates.SWEEP.substitute(values),
        "README.md": common.README.substitute(values),
    }


def write_skeleton(name: str, parent: Path, kind: str = "system") -> Path:
    """Write the package into ``parent/phbench-<name>`` (which must not exist); returns it."""
    files = skeleton(name, kind)
    folder = parent / f"phbench-{name.replace('_', '-')}"
    if folder.exists():
        raise PhbenchError(f"{folder} already exists; choose another name or --dir")
    for relative, text in files.items():
        path = folder / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return folder
