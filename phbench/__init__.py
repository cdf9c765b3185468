"""phbench: benchmarks for co-learning port-Hamiltonian models and energy-shaping control.

The public API that plugins and users import lives here; everything else is private.
"""

from phbench._hookspecs import hookimpl
from phbench.backend import Backend
from phbench.controller import Controller, ControllerSettings
from phbench.core import PortHamiltonian
from phbench.errors import PhbenchError, PluginError
from phbench.registry import Registry, default_registry, load_registry
from phbench.system import Parameter, System, Task, constant_matrix, diagonal_matrix, standard_tasks

__version__ = "0.1.0"

__all__ = [
    "Backend",
    "Controller",
    "ControllerSettings",
    "Parameter",
    "PhbenchError",
    "PluginError",
    "PortHamiltonian",
    "Registry",
    "System",
    "Task",
    "__version__",
    "constant_matrix",
    "default_registry",
    "diagonal_matrix",
    "hookimpl",
    "load_registry",
    "standard_tasks",
]
