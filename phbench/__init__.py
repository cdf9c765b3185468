"""phbench: benchmarks for co-learning port-Hamiltonian models and energy-shaping control.

This module is the public API: every name a system, controller or backend plugin needs,
and what a script needs to run one, is here. Plugins import phbench only through it (an
import contract in CI checks the built-in plugins and the example package); every other
module is private and may change. Importing it loads numpy, pluggy and phbench's core,
never an array library: a backend plugin imports its own (torch, jax) when constructed.

- plugins and the registry: ``hookimpl``, ``Registry``, ``default_registry``,
  ``load_registry``, ``PluginLoadWarning``;
- systems: ``System``, ``Parameter``, ``Task``, ``standard_tasks``, ``constant_matrix``,
  ``diagonal_matrix``; the pH core ``PortHamiltonian`` (a system bound to a backend);
- controllers: ``Controller``, ``ControllerSettings``, ``GainController`` and the helpers
  of their laws and networks (``input_scales``, ``state_features``, ``target_error``,
  ``left_pseudo_inverse_apply``, ``potential_gradient``, ...); networks ``mlp_init``,
  ``mlp_apply``, ``mlp_apply_with_tangents``, ``activation``, ``softplus``;
- learned models: ``LearnedModel`` (the base of model plugins), the bound model classes
  ``Hamiltonian`` and ``VectorField``, ``bind``, ``STRUCTURES``, ``carries``, and the
  helpers ``coordinate_features``, ``coordinate_feature_count``, ``check_widths``;
- backends: ``Backend``, ``Method``, ``METHODS``, ``DTYPES``, ``RK4_TABLEAU``,
  ``check_method``, ``SHARDS_ENV``, the parameter trees ``tree_map``, ``tree_leaves``, and
  the optimizers ``Optimizer``, ``OptimizerSettings``;
- rollouts: ``time_grid``, ``sample_initial_states``, ``constant_input_rollout``,
  ``trajectory_table``;
- errors: ``PhbenchError`` (one line, exit status 2), ``PluginError``.
"""

from phbench._hookspecs import hookimpl
from phbench.backend import (
    DTYPES,
    METHODS,
    RK4_TABLEAU,
    SHARDS_ENV,
    Backend,
    Method,
    check_method,
    time_grid,
)
from phbench.control_helpers import (
    configuration_features,
    configuration_width,
    diagonal_matrices,
    gain_params,
    held_time,
    input_scales,
    left_pseudo_inverse_apply,
    matvec,
    periodic_flags,
    potential_gradient,
    quadratic_shaped_energy,
    quadratic_shaped_energy_rate,
    state_features,
    state_width,
    target_error,
    wrap_error,
)
from phbench.controller import Controller, ControllerSettings, require_applicable, split_constants
from phbench.core import STRUCTURES, Hamiltonian, PortHamiltonian, VectorField, bind, carries
from phbench.errors import PhbenchError, PluginError
from phbench.gain_controller import GainController
from phbench.learned_model import (
    LearnedModel,
    NetworkSettings,
    check_widths,
    coordinate_feature_count,
    coordinate_features,
)
from phbench.nn import (
    ACTIVATIONS,
    activation,
    flatten_tree,
    mlp_apply,
    mlp_apply_with_tangents,
    mlp_init,
    softplus,
    softplus_with_slope_floor,
    tree_leaves,
    tree_map,
    unflatten_tree,
)
from phbench.optim import OPTIMIZERS, Optimizer, OptimizerSettings
from phbench.registry import PluginLoadWarning, Registry, default_registry, load_registry
from phbench.simulate import constant_input_rollout, sample_initial_states, trajectory_table
from phbench.system import Parameter, System, Task, constant_matrix, diagonal_matrix, standard_tasks

__version__ = "0.1.0"

__all__ = [
    "ACTIVATIONS",
    "DTYPES",
    "METHODS",
    "OPTIMIZERS",
    "RK4_TABLEAU",
    "SHARDS_ENV",
    "STRUCTURES",
    "Backend",
    "Controller",
    "ControllerSettings",
    "GainController",
    "Hamiltonian",
    "LearnedModel",
    "Method",
    "NetworkSettings",
    "Optimizer",
    "OptimizerSettings",
    "Parameter",
    "PhbenchError",
    "PluginError",
    "PluginLoadWarning",
    "PortHamiltonian",
    "Registry",
    "System",
    "Task",
    "VectorField",
    "__version__",
    "activation",
    "bind",
    "carries",
    "check_method",
    "check_widths",
    "configuration_features",
    "configuration_width",
    "constant_input_rollout",
    "constant_matrix",
    "coordinate_feature_count",
    "coordinate_features",
    "default_registry",
    "diagonal_matrices",
    "diagonal_matrix",
    "flatten_tree",
    "gain_params",
    "held_time",
    "hookimpl",
    "input_scales",
    "left_pseudo_inverse_apply",
    "load_registry",
    "matvec",
    "mlp_apply",
    "mlp_apply_with_tangents",
    "mlp_init",
    "periodic_flags",
    "potential_gradient",
    "quadratic_shaped_energy",
    "quadratic_shaped_energy_rate",
    "require_applicable",
    "sample_initial_states",
    "softplus",
    "softplus_with_slope_floor",
    "split_constants",
    "standard_tasks",
    "state_features",
    "state_width",
    "target_error",
    "time_grid",
    "trajectory_table",
    "tree_leaves",
    "tree_map",
    "unflatten_tree",
    "wrap_error",
]
