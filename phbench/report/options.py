"""The options of an experiment kind as a Markdown table, made from its options model.

One row per field of the kind's ``ExperimentOptions`` model, in declaration order: the YAML
key (``base.options.<key>``), its type (a ``Literal`` as its choices), the default
(``required`` when there is none), the constraints pydantic enforces (``> 0``, ``>= 1``,
``<= 1``, ``at least 1 item``) and the field's description. The docs embed these tables as
generated blocks (``<!-- phbench options KIND -->``, ``phbench.report.generated``), so the
documented options are the validated ones.
"""

from __future__ import annotations

import json
import types
import typing
from typing import Any

import annotated_types
from pydantic.fields import FieldInfo

from phbench.experiments.base import get_kind

HEADER = "| option | type | default | constraint | meaning |\n|:---|:---|:---|:---|:---|\n"


def type_text(annotation: Any) -> str:
    """A readable type: ``float``, ``rk4 | dopri5``, ``list[int]``, ``float | none``."""
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return " \\| ".join(str(choice) for choice in typing.get_args(annotation))
    if origin in (typing.Union, types.UnionType):
        return " \\| ".join(type_text(arg) for arg in typing.get_args(annotation))
    if annotation is type(None):
        return "none"
    if origin is not None:
        return f"{origin.__name__}[{', '.join(type_text(a) for a in typing.get_args(annotation))}]"
    return getattr(annotation, "__name__", str(annotation))


def default_text(field: FieldInfo) -> str:
    """The default as YAML would write it (``true``, ``none``, ``[50, 50]``), or ``required``."""
    if field.is_required():
        return "required"
    value = field.get_default(call_default_factory=True)
    if value is None:
        return "none"
    return value if isinstance(value, str) else json.dumps(value)


CONSTRAINTS: tuple[tuple[type, str, str], ...] = (
    (annotated_types.Gt, "gt", "> {}"),
    (annotated_types.Ge, "ge", ">= {}"),
    (annotated_types.Lt, "lt", "< {}"),
    (annotated_types.Le, "le", "<= {}"),
    (annotated_types.MinLen, "min_length", "at least {} item(s)"),
)


def constraint_text(field: FieldInfo) -> str:
    """The bounds pydantic checks, joined by commas (empty when none)."""
    parts = []
    for item in field.metadata:
        for kind, attribute, template in CONSTRAINTS:
            if isinstance(item, kind):
                parts.append(template.format(getattr(item, attribute)))
    return ", ".join(parts)


def cell(text: str) -> str:
    """``text`` safe inside a Markdown table cell (its pipes escaped)."""
    return text.replace("|", "\\|")


def markdown_options(kind_name: str) -> str:
    """The options table of the experiment kind ``kind_name``."""
    model = get_kind(kind_name).options
    rows = [
        f"| `{name}` | {type_text(field.annotation)} | {default_text(field)} | "
        f"{constraint_text(field)} | {cell(field.description or '')} |\n"
        for name, field in model.model_fields.items()
    ]
    return HEADER + "".join(rows)
