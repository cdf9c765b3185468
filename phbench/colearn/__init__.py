"""Co-learning of a port-Hamiltonian model and an energy-shaping controller.

- ``steps``: data mixing, the bound learned model and the naive joint step;
- ``loop``: Phase 0 and Phase 1 of the paper's Fig. 1.

Training on a known plant (the exact and perturbed paradigms), the per-phase records and
the progress lines live in ``phbench.policy``, which the loop uses for its phi-steps.
"""

from phbench.colearn.loop import ColearnSettings, colearn

__all__ = ["ColearnSettings", "colearn"]
