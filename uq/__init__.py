"""Uncertainty quantification of the joint design.

Laid out like SALib: samplers in :mod:`uq.sample` and their analyses in
:mod:`uq.analyze`, one method per module (``sample.sobol`` with
``analyze.sobol``; ``sample.montecarlo`` with ``analyze.robustness``).
:mod:`uq.inputs` maps unit-cube samples to the study's uncertain inputs,
:mod:`uq.parallel` runs chunked evaluations on joblib (loky, Dask, Ray),
:mod:`uq.robust` defines the robust-optimum problem and :mod:`uq.run` the
study-level steps.
"""
