"""Uncertainty quantification of the joint design, forward and inverse.

Laid out like SALib: samplers in :mod:`uq.sample` and their analyses in
:mod:`uq.analyze`, one method per module (``sample.saltelli`` with
``analyze.sobol``; ``sample.montecarlo`` with ``analyze.robustness``).
:mod:`uq.inputs` defines the uncertain inputs and maps unit-cube samples to
per-sample model inputs, :mod:`uq.evaluate` evaluates a model function on
them, :mod:`uq.parallel` runs chunked evaluations on joblib (loky, Dask,
Ray), :mod:`uq.steps` chains sampling, evaluation and analysis,
:mod:`uq.robust` defines the robust-optimum problem, and :mod:`uq.calibrate`
is the inverse UQ (calibration on measured data). This package imports
nothing of ``optimise`` or ``reports``: it takes plain model inputs.
"""

from .analyze.robustness import RobustnessResult
from .analyze.sobol import SobolResult
from .inputs import INPUTS, Nominal, Overrides, UncertainInput, UncertainInputs
from .robust import RobustOptimumResult, RobustProblem
from .steps import Backend, SensitivityResult, montecarlo, sobol

__all__ = [
    "INPUTS",
    "Backend",
    "Nominal",
    "Overrides",
    "RobustOptimumResult",
    "RobustProblem",
    "RobustnessResult",
    "SensitivityResult",
    "SobolResult",
    "UncertainInput",
    "UncertainInputs",
    "montecarlo",
    "sobol",
]
