"""Compiled programs shared by every run in a process: one compile per structure.

A sweep builds each run's plant and backend afresh. A program that closed over the plant
would hold its parameter values as constants and be compiled again for every run. A
*plant program* instead takes the plant's parameter values as its first argument, traced
like any other input, and is built once per *structure key*: the backend's
``program_key`` (its class, dtype, device...), the system's class and what the caller
names (the time grid, the solver, ...). On JAX, ``jax.jit`` then compiles it once per
shape of its arguments: the runs of a sweep over parameter values, seeds and initial
states of one shape share one compile. On torch a program is plain Python and the cache
only saves rebuilding it.

Parameter values are scalars for one plant or arrays of shape (P,) for a batch of P plants
paired with a batch of P states (``plant_batch``).

A learned model is data the same way: any model with ``values`` (a tree of arrays),
``with_values(tree)`` and ``program_key()`` (what its programs close over besides the
values) is traced like a system (``phbench.LearnedModel``: its weights), bound by the class of
its structure (``phbench.core.bind``). A
co-learning run's models of every phase then share the compiles of their records.
"""

from __future__ import annotations

import functools
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from phbench.backend import Backend
from phbench.core import PortHamiltonian
from phbench.nn import tree_map
from phbench.system import System

Array = Any

#: Programs kept per process; the least recently used goes first (memory stays bounded in
#: a long sweep over many structures).
CAPACITY = 64

_programs: OrderedDict[tuple[Any, ...], Callable[..., Any]] = OrderedDict()


def shared_program(
    backend: Backend, key: tuple[Any, ...], build: Callable[[], Callable[..., Any]]
) -> Callable[..., Any]:
    """The program ``backend.jit(build())``, built once per ``(backend.program_key(), key)``.

    ``key`` must name everything ``build``'s program closes over besides the backend (its
    code included): two calls with equal keys get the same program.
    """
    full = (*backend.program_key(), *key)
    program = _programs.get(full)
    if program is None:
        program = backend.jit(build())
        _programs[full] = program
        if len(_programs) > CAPACITY:
            _programs.popitem(last=False)
    else:
        _programs.move_to_end(full)
    return program


def parameter_values(system: Any, backend: Backend) -> Any:
    """The system's parameter values as backend arrays: name -> array of shape () for one
    plant, (P,) for a batch of plants (``plant_batch``); a learned model's weight tree."""
    return tree_map(backend.asarray, system.values)


def plant_batch(system: System, draws: Sequence[Mapping[str, float]], backend: Backend) -> System:
    """P plants as one system whose parameter values are arrays (P,): the p-th entry from
    ``draws[p]`` (a parameter a draw leaves out keeps the system's value). Bound to a
    backend, it is evaluated on a batch of P states, state p on plant p."""
    return system.with_values(
        {
            key: backend.asarray(np.array([draw.get(key, value) for draw in draws], dtype=float))
            for key, value in system.values.items()
        }
    )


def plant_program(
    ph: PortHamiltonian, key: tuple[Any, ...], body: Callable[..., Any]
) -> Callable[..., Any]:
    """``body(ph, *args)`` compiled with the plant's parameter values as traced arguments.

    Arguments:
        ph: the plant, a ``System`` (one plant, or a batch from ``plant_batch``) or a
            learned model with ``program_key`` (see the module), bound to a backend.
        key: everything ``body`` closes over (a time grid, a solver name, ...); the
            body's own name is added.
        body: ``body(traced_ph, *args)``, where ``traced_ph`` is the plant with its
            parameters replaced by traced values.

    Returns:
        ``f(*args) = body(ph, *args)``, compiled once per structure and argument shape.
        A model without ``program_key`` gets the body itself, uncompiled.
    """
    system, backend = ph.system, ph.backend
    if not hasattr(system, "program_key"):
        return functools.partial(body, ph)

    def build() -> Callable[..., Any]:
        def program(traced: Mapping[str, Array], *args: Any) -> Any:
            return body(type(ph)(system.with_values(traced), backend), *args)

        return program

    name = (body.__module__, body.__qualname__)
    program = shared_program(backend, (*system.program_key(), *name, *key), build)
    return functools.partial(program, parameter_values(system, backend))


def clear() -> None:
    """Forget every shared program, and with it its compiled code: the next call of each
    builds and compiles it again."""
    _programs.clear()
