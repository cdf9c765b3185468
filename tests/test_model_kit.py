"""The contract kit of model plugins: every built-in model passes it, a model with one
mistake fails the check that names it, ``phbench check-plugin`` runs it, and ``phbench
new-plugin --kind model`` writes a package whose own tests (the kit included) and
``check-plugin`` pass once installed.

The kit's model cases run over every built-in model as this suite's matrix
(``tests/conftest.py::test_model_power_balance[torsional-neural_ph-torch]``, ...), so here
only their listing is checked. The skeleton's install and pytest run is in the ``long``
tier.
"""

from __future__ import annotations

import dataclasses
import re
import types
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from distributions import installed_skeleton, run_phbench

from phbench import LearnedModel, constant_matrix, hookimpl
from phbench.cli.templates import skeleton
from phbench.registry import REFERENCE_BACKEND, Registry, default_registry
from phbench.testing import CHECKS, Case, contract_cases, run_case
from phbench.testing.cases import ENERGY_CHECKS, MASS_CHECKS, MODEL_SCOPES

#: the built-in model plugins, and the checks a model without energy does not get
BUILTIN_MODELS = ("neural_ph", "hnn", "neural_ode")
NOT_LISTED = {"neural_ode": ENERGY_CHECKS | MASS_CHECKS, "hnn": MASS_CHECKS}
#: the built-in plants every model is checked on here (the suite's matrix adds the example)
SYSTEMS = ("planar", "torsional", "two_link")
MODEL_CHECKS = {check for check, (scope, _) in CHECKS.items() if scope in MODEL_SCOPES}


def _installed_models() -> list[str]:
    """The built-in models that import (a plugin still being written may not)."""
    names = default_registry().names("model")
    return [name for name in BUILTIN_MODELS if name in names]


@pytest.fixture(scope="module")
def builtin_registry() -> Registry:
    """Both built-in backends, the three built-in plants and the built-in models."""
    registry = Registry()
    registry.load_entry_points(["torch", "jax", *SYSTEMS, *BUILTIN_MODELS])
    return registry


@pytest.mark.parametrize("name", _installed_models())
def test_every_builtin_model_gets_every_model_case(builtin_registry: Registry, name: str) -> None:
    """A model's cases are every model check on every built-in plant (their verdicts are
    this suite's matrix, tests/conftest.py); a vector field has no energy, so its structure
    and power balance are not listed, and only a model with M^-1 gets its conditioning."""
    cases = contract_cases(builtin_registry, {name})
    assert {case.check for case in cases} == MODEL_CHECKS - NOT_LISTED.get(name, set())
    assert {case.system for case in cases} == {"", *SYSTEMS}


def test_a_model_is_checked_on_the_reference_backend_unless_backends_are_named() -> None:
    """A model's cases are its own: a plant or a backend under test does not run them; a
    backend named beside the model gets its per-backend checks."""
    registry = default_registry()
    model = _installed_models()[0]
    assert not [c for c in contract_cases(registry, {"torsional", "jax"}) if c.model]
    per_backend = [c for c in contract_cases(registry, {model}) if c.backend]
    assert {c.backend for c in per_backend} == {REFERENCE_BACKEND}
    named = [c for c in contract_cases(registry, {model, "jax"}) if c.model and c.backend]
    assert {c.backend for c in named} == {"jax"}
    assert Case("model_dynamics", "torsional", model=model, backend="torch").id == (
        f"torsional-{model}-torch"
    )


# -- models with one mistake each ----------------------------------------------------------
def _template_model() -> type[LearnedModel]:
    """The model ``phbench new-plugin --kind model`` writes (a small learned pH model),
    built from the template's module text: the correct model the broken ones start from."""
    namespace: dict[str, Any] = {}
    exec(skeleton("good_model", "model")["phbench_good_model.py"], namespace)
    return namespace["GoodModel"]


GoodModel = _template_model()


class AsymmetricInverse(GoodModel):  # type: ignore[misc, valid-type]
    """A coupling added to one corner of M^-1 only."""

    name = "asymmetric_inverse"

    def mass_inv(self, xp: Any, q: Any) -> Any:
        corner = [[0.3 if j == i + 1 else 0.0 for j in range(self.n)] for i in range(self.n)]
        return super().mass_inv(xp, q) + constant_matrix(xp, q, corner)


class NegativeDamping(GoodModel):  # type: ignore[misc, valid-type]
    """D = -diag(softplus(d)): the sign of the damping lost, the model pumps energy."""

    name = "negative_damping"

    def damping(self, xp: Any, q: Any) -> Any:
        return -super().damping(xp, q)


class FlatField(LearnedModel):
    """A vector field that returns only the velocity half of f: (B, n) instead of (B, 2n)."""

    name = "flat_field"
    structure = "vector_field"
    Settings = GoodModel.Settings

    @classmethod
    def init_params(cls, system: Any, settings: Any, seed: int) -> dict[str, Any]:
        return {"gain": np.random.default_rng(seed).uniform(0.5, 1.5, system.n)}

    def vector_field(self, xp: Any, z: Any, u: Any) -> Any:
        return self.params["gain"] * z[:, self.n :]


@dataclasses.dataclass  # not frozen
class ThawedSettings:
    hidden: tuple[int, ...] = (8,)


class ThawedModel(FlatField):
    """Settings that are a plain, mutable (and unhashable) dataclass."""

    name = "thawed_model"
    Settings = ThawedSettings


class UnseededModel(GoodModel):  # type: ignore[misc, valid-type]
    """init_params draws its damping from numpy's global generator, not from the seed."""

    name = "unseeded_model"

    @classmethod
    def init_params(cls, system: Any, settings: Any, seed: int) -> dict[str, Any]:
        params = super().init_params(system, settings, seed)
        return params | {"damping": np.random.default_rng().uniform(-3.0, -2.0, system.n)}


class WeightKeyed(GoodModel):  # type: ignore[misc, valid-type]
    """program_key names a weight: every parameter update would compile a new program."""

    name = "weight_keyed"

    def program_key(self) -> tuple[Any, ...]:
        return (*super().program_key(), float(np.asarray(self.params["potential"][-1]["b"])[0]))


class ColumnEnergy(LearnedModel):
    """A Hamiltonian model whose H keeps its output column: (B, 1) instead of (B,)."""

    name = "column_energy"
    structure = "hamiltonian"
    Settings = GoodModel.Settings

    @classmethod
    def init_params(cls, system: Any, settings: Any, seed: int) -> dict[str, Any]:
        return {"mass": np.random.default_rng(seed).uniform(0.5, 1.5, system.n)}

    def hamiltonian(self, xp: Any, z: Any) -> Any:
        p = z[:, self.n :]
        return xp.sum(0.5 * p**2 / self.params["mass"], axis=-1, keepdims=True)

    def input_matrix(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, np.eye(self.n)[:, : self.m].tolist())

    def damping(self, xp: Any, q: Any) -> Any:
        return constant_matrix(xp, q, np.zeros((self.n, self.n)).tolist())


#: model -> (the check that must fail, the system it runs on, a phrase of the reason)
BROKEN: dict[type[LearnedModel], tuple[str, str, str]] = {
    AsymmetricInverse: ("model_structure", "two_link", "M^-1(q) is not symmetric at q = ("),
    NegativeDamping: ("model_structure", "torsional", "D(q) is not positive semidefinite at q"),
    FlatField: (
        "model_dynamics",
        "torsional",
        "f(z, u) has shape (24, 1) for z of shape (24, 2) and u of shape (24, 1), "
        "expected (24, 2) (initial parameters, seed 0)",
    ),
    ThawedModel: ("model_declaration", "", "Settings ThawedSettings must be a frozen dataclass"),
    UnseededModel: (
        "model_parameters",
        "torsional",
        "init_params with seed 0 gives different values of 'damping' on two calls",
    ),
    WeightKeyed: (
        "model_parameters",
        "torsional",
        "program_key() differs between two models that differ only in their parameters",
    ),
    ColumnEnergy: (
        "model_structure",
        "torsional",
        "hamiltonian returned shape (24, 1) for z of shape (24, 2), expected (24,)",
    ),
}


@pytest.fixture(scope="module")
def broken_registry() -> Registry:
    """The torch backend, two plants, the template's model and the broken ones."""
    module = types.ModuleType("broken_models")
    module.phbench_models = hookimpl(lambda: [GoodModel, *BROKEN])  # type: ignore[attr-defined]
    registry = Registry()
    registry.load_entry_points(["torch", "torsional", "two_link"])
    registry.register(module, "broken_models", "broken-models", "0")
    return registry


@pytest.mark.parametrize("factory", list(BROKEN), ids=lambda factory: factory.name)
def test_each_model_defect_fails_the_check_that_names_it(
    broken_registry: Registry, factory: type[LearnedModel]
) -> None:
    check, system, phrase = BROKEN[factory]
    backend = "torch" if CHECKS[check][0] == "model_backend" else None
    result = run_case(Case(check, system, model=factory.name, backend=backend), broken_registry)
    assert result.status == "fail", result
    assert phrase in result.reason, result.reason
    assert "\n" not in result.reason


def test_the_template_model_passes(broken_registry: Registry) -> None:
    """Every case of the template's model passes (parity skipped: one backend)."""
    results = [
        run_case(c, broken_registry) for c in contract_cases(broken_registry, {"good_model"})
    ]
    assert {r.case.check for r in results} == MODEL_CHECKS
    assert [(r.case.id, r.case.check, r.reason) for r in results if r.status == "fail"] == []
    assert {r.case.check for r in results if r.status == "skip"} == {"model_parity"}


# -- the command line ------------------------------------------------------------------------
def test_check_plugin_runs_the_model_checks() -> None:
    model = _installed_models()[0]
    checks = ("--check", "model_declaration", "--check", "model_power_balance")
    result = run_phbench(None, "check-plugin", model, *checks)
    assert result.returncode == 0, result.stdout + result.stderr
    rows = {tuple(line.split()[:3]) for line in result.stdout.splitlines()}
    assert ("model_declaration", model, "pass") in rows
    for system in SYSTEMS:
        assert ("model_power_balance", f"{system}-{model}-torch", "pass") in rows, result.stdout
    assert " 0 failed" in result.stdout.splitlines()[-1]


def test_new_plugin_refuses_an_installed_model_name() -> None:
    model = _installed_models()[0]
    result = run_phbench(None, "new-plugin", model, "--kind", "model")
    assert result.returncode == 2
    assert result.stderr.startswith(f"error: a model named {model!r} is already installed")
    assert len(result.stderr.splitlines()) == 1


# -- the template ------------------------------------------------------------------------
#: the pytest -k selection of the package's tests (torch only, one built-in plant: the jax
#: parity compiles, and check-plugin below runs every case), its own test, kit cases among
#: those passed
NAME = "tiny_ph"
SELECTION = "not conftest or declaration or (torsional and not parity)"
OWN = {"test_unforced_it_only_dissipates_and_v_is_anchored"}
KIT_CASES = {"test_model_declaration[tiny_ph]", "test_model_power_balance[torsional-tiny_ph-torch]"}


@pytest.mark.long
def test_new_model_plugin_skeleton_installs_and_passes_its_tests(tmp_path: Path) -> None:
    """Write the model skeleton, pip-install it into a folder and run its pytest (its own
    test and the kit's cases, collected through the one conftest line), then
    ``phbench check-plugin`` on it: every case on the built-in plants and backends."""
    site, output = installed_skeleton(tmp_path, NAME, "model", SELECTION)
    passed = set(re.findall(r"::(\S+) PASSED", output))
    assert passed >= OWN | KIT_CASES, output[-3000:]
    kit = {name.split("[")[0].removeprefix("test_") for name in passed - OWN}
    assert kit == MODEL_CHECKS - {"model_parity"}
    only = {"PHBENCH_PLUGINS": ",".join((NAME, "torch", "jax", *SYSTEMS))}
    checked = run_phbench(site, "check-plugin", NAME, env=only, timeout=600)
    assert checked.returncode == 0, checked.stdout + checked.stderr
    cases = 1 + len(SYSTEMS) * (len(MODEL_CHECKS) - 1)
    assert checked.stdout.splitlines()[-1].startswith(f"{cases} passed, 0 failed, 0 skipped")
