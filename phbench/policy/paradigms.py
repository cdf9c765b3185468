"""Model paradigms: which design model a controller is trained on.

The controller is always evaluated on the TRUE plant; only its design model differs:

- ``exact``: the true plant itself;
- ``perturbed``: the true plant with relative parameter errors, value -> value (1 + e);
- ``learned``: a model of the run's model plugin (``model:``, default ``neural_ph``; any
  ``phbench.LearnedModel`` whose structure the controller can use) co-learned with the
  controller (``phbench.colearn.loop``, not here).

Perturbations are given per *role* (the seed's sensitivity study: stiffness +12.56 %,
damping +8.17 %, inertia +11.31 %, potential scale +16.44 %) or per parameter name. Each
system maps the roles onto its own parameters (``System.perturbation_roles``); the table
of the built-in systems' maps is in docs/colearn.md. A role a system does not map is
skipped (the planar pendulum has no spring, no damping and no parameter that scales its
inertia m l^2 alone, so only its potential is perturbed by role); a key that is neither a
role nor a parameter of the system is an error.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Literal

from phbench.errors import PhbenchError
from phbench.system import PERTURBATION_ROLES, System

Paradigm = Literal["exact", "perturbed", "learned"]
PARADIGMS: tuple[str, ...] = ("exact", "perturbed", "learned")

#: Relative parameter errors of the seed's sensitivity study (two-link swing-up).
SEED_PERTURBATION: dict[str, float] = {
    "stiffness": 0.1256,
    "damping": 0.0817,
    "inertia": 0.1131,
    "potential": 0.1644,
}


def parameter_errors(system: System, errors: Mapping[str, float]) -> dict[str, float]:
    """Relative error per parameter name from errors keyed by role or parameter name."""
    roles = system.perturbation_roles
    resolved: dict[str, float] = {}
    for key, error in errors.items():
        if key in PERTURBATION_ROLES:
            names: tuple[str, ...] = roles.get(key, ())
        elif key in system.parameters:
            names = (key,)
        else:
            known = ", ".join(sorted({*PERTURBATION_ROLES, *system.parameters}))
            raise PhbenchError(
                f"{key!r} is neither a perturbation role nor a parameter of system "
                f"{system.name!r} (known: {known})"
            )
        for name in names:
            resolved[name] = float(error)
    return resolved


def perturbed_system(system: System, errors: Mapping[str, float]) -> System:
    """A copy of ``system`` with each mapped parameter scaled by (1 + relative error)."""
    values = dict(system.values)
    for name, error in parameter_errors(system, errors).items():
        if not error > -1:
            raise PhbenchError(f"a relative error must be > -1, got {error} for {name!r}")
        values[name] = system.values[name] * (1.0 + error)
    return type(system)(**values)


def check_paradigm(paradigm: str) -> None:
    if paradigm not in PARADIGMS:
        raise PhbenchError(f"paradigm must be one of {', '.join(PARADIGMS)}, got {paradigm!r}")
