"""Hook specifications: what a phbench plugin may provide.

A plugin is a Python module (or object) found through the entry-point group ``phbench``.
It implements one or more of the hooks below with the ``phbench.hookimpl`` marker. Every
hook returns a list of *factories*: classes with a class attribute ``name`` (unique within
its kind) that phbench instantiates on demand. Heavy imports (torch, jax) belong inside the
factories, not at module import, so that ``phbench list`` stays fast.
"""

from __future__ import annotations

from typing import Any

import pluggy

PROJECT = "phbench"
ENTRY_POINT_GROUP = "phbench"

hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def phbench_systems() -> list[type[Any]]:
    """Return system classes (subclasses of ``phbench.System``).

    Called once when the registry loads. Each class declares ``name``, ``n``, ``m``,
    ``angles``, ``periodic``, ``parameters`` and ``tasks`` and implements the four pH
    functions of q (``mass_inv``, ``potential``, ``input_matrix``, ``damping``).
    """


@hookspec
def phbench_controllers() -> list[type[Any]]:
    """Return controller classes: trainable parameters, their initialisation and
    u(t, z; params, model) for any pH system ``model``.

    Called once when the registry loads.
    """


@hookspec
def phbench_backends() -> list[type[Any]]:
    """Return backend classes (subclasses of ``phbench.Backend``).

    Called once when the registry loads. A backend owns arrays, dtype, device, autodiff
    and ODE integration; its constructor may import its array library.
    """


@hookspec
def phbench_models() -> list[type[Any]]:
    """Return learned-model classes (subclasses of ``phbench.LearnedModel``): a model of a
    plant with trainable parameters, its settings and its ``structure`` trait (pH
    functions, a Hamiltonian, or only a vector field f(z, u)).

    Called once when the registry loads. Co-learning and the ``fit`` kind learn the model
    a run names (``model:``).
    """


@hookspec
def phbench_experiments() -> list[Any]:
    """Return experiment kinds (``phbench.experiments.base.ExperimentKind``: a name, an
    options model and ``run(spec) -> ExperimentResult``; declared with
    ``@phbench.experiments.base.experiment``, returned as ``kind_of(run)``).

    Called once when the registry loads. A kind is what one run of a sweep does; the
    built-in ``simulate``, ``fit``, ``policy`` and ``colearn`` register through this hook.
    """
