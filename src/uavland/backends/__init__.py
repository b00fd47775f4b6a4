"""Solver back-ends behind :func:`uavland.integrate.integrate` (selected by ``solver=``).

``cvode``: SUNDIALS CVODE through scikit-sundae on the compiled model; ``_record``: sample
storage (``t_eval`` / ``max_points``) and Hermite dense output; ``diagnostics``: the compiled
path of :func:`uavland.metrics.evaluate_trajectory`. The scipy steppers live in
:mod:`uavland.integrate`.
"""
