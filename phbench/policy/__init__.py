"""Policy optimization and its runs on a known plant.

- ``costs``: the task costs and the dissipation regularizer;
- ``training``: training by backpropagation through rollouts of a pH model;
- ``baselines``: the coarse gain grid of gain controllers;
- ``evaluation``: a trained controller's episodes on the true plant;
- ``paradigms``: the exact and perturbed design plants;
- ``records``, ``recorder``: model errors and policy metrics on the true plant per phase;
- ``known_plant``: phi_0, the phi-step and the exact / perturbed run;
- ``progress``: the per-phase progress line.
"""
