"""A surrogate of an expensive model output, with its error measured on held-out points.

Where an output costs too much to compute for every sample of an analysis (the
capture tolerance of a Sobol sample of the design space: a few hundred contact
cases a design), the analysis runs on a surrogate fitted on computed points and
checked on other computed points it was not fitted on. The surrogate is a
radial-basis interpolant (scipy's :class:`~scipy.interpolate.RBFInterpolator`,
thin-plate spline with a linear polynomial tail) on standardised features, with a
small smoothing so that an output computed to a finite resolution (a bisection)
is not interpolated exactly through its quantisation steps. :attr:`Surrogate.error`
records, per output, the held-out root-mean-square and largest errors, the spread
of the held-out values and R^2: the figure an analysis on the surrogate is
reported with.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import RBFInterpolator

__all__ = ["Surrogate"]


@dataclass(frozen=True)
class Surrogate:
    """A fitted surrogate ``features (N, d) -> outputs (N, m)`` and its held-out error.

    Build with :meth:`fit`. Attributes: ``names`` of the m outputs, ``error`` (per
    output: ``rmse``, ``max_abs``, ``std_test`` of the held-out values, ``r2``, and
    the point counts ``train`` and ``test``).
    """

    names: tuple[str, ...]
    error: dict
    _mean: np.ndarray = field(repr=False)
    _scale: np.ndarray = field(repr=False)
    _rbf: RBFInterpolator = field(repr=False)

    @classmethod
    def fit(
        cls,
        names,
        features_train: np.ndarray,
        values_train: np.ndarray,
        features_test: np.ndarray,
        values_test: np.ndarray,
        *,
        smoothing: float = 1e-3,
    ) -> Surrogate:
        """Fit on the training points, measure the error on the test points.

        Parameters
        ----------
        names : sequence of str
            The m output names.
        features_train, values_train : (n, d), (n, m) arrays
        features_test, values_test : (t, d), (t, m) arrays
            Computed points the fit does not see.
        smoothing : float
            Of :class:`~scipy.interpolate.RBFInterpolator`, on features standardised
            to unit variance (fixed: not tuned on the test points).
        """
        Ft, Yt = np.atleast_2d(features_train), np.asarray(values_train, float)
        Fv, Yv = np.atleast_2d(features_test), np.asarray(values_test, float)
        Yt, Yv = Yt.reshape(len(Ft), -1), Yv.reshape(len(Fv), -1)
        names = tuple(names)
        if Yt.shape[1] != len(names):
            raise ValueError(f"{Yt.shape[1]} output columns for {len(names)} names")
        if not (np.isfinite(Yt).all() and np.isfinite(Yv).all()):
            raise ValueError("the surrogate's training and test values must be finite")
        mean = Ft.mean(axis=0)
        scale = np.where(Ft.std(axis=0) > 0, Ft.std(axis=0), 1.0)
        rbf = RBFInterpolator(
            (Ft - mean) / scale, Yt, kernel="thin_plate_spline", degree=1, smoothing=smoothing
        )
        pred = rbf((Fv - mean) / scale)
        err = {}
        for j, n in enumerate(names):
            e = pred[:, j] - Yv[:, j]
            var = float(np.var(Yv[:, j]))
            err[n] = {
                "rmse": float(np.sqrt(np.mean(e**2))),
                "max_abs": float(np.max(np.abs(e))),
                "std_test": float(np.sqrt(var)),
                "r2": float(1.0 - np.mean(e**2) / var) if var > 0 else None,
                "train": len(Ft),
                "test": len(Fv),
            }
        return cls(names, err, mean, scale, rbf)

    def __call__(self, features: np.ndarray) -> np.ndarray:
        """The predicted outputs (N, m)."""
        return self._rbf((np.atleast_2d(features) - self._mean) / self._scale)
