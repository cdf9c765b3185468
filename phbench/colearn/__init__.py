"""Co-learning of a port-Hamiltonian model and an energy-shaping controller (issue 5).

- ``paradigms``: exact / perturbed / learned design models, the perturbation mapping;
- ``steps``: data mixing, theta-step, phi-step and the naive joint step;
- ``loop``: Phase 0 and Phase 1 of the paper's Fig. 1, and fixed-plant training;
- ``records``: model errors and policy metrics on the true plant per phase;
- ``progress``: the per-phase progress line.
"""

from phbench.colearn.loop import ColearnResult, ColearnSettings, colearn, train_on_plant
from phbench.colearn.paradigms import PARADIGMS, SEED_PERTURBATION, perturbed_system
from phbench.colearn.records import RecordSettings

__all__ = [
    "PARADIGMS",
    "SEED_PERTURBATION",
    "ColearnResult",
    "ColearnSettings",
    "RecordSettings",
    "colearn",
    "perturbed_system",
    "train_on_plant",
]
