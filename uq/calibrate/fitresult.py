"""A fitted hypothesis (:class:`Fit`) and the fit's fixed layout (initial-condition units,
measured channels), shared by the problem (:mod:`.engine`) and its two fits
(:mod:`.vpfit`, linear; :mod:`.nlfit`, nonlinear)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Fit", "IC_UNITS", "CHANNELS"]

#: Units of the initial conditions (x0, z0, th0, vx0, vz0, vth0) inside the fit.
IC_UNITS = np.array([1e-4, 1e-4, 1e-3, 1e-3, 1e-2, 1e-1])
#: Measured channels of the likelihood.
CHANNELS = ("F_ch0", "F_ch1", "x", "z", "theta")


@dataclass
class Fit:
    """A fitted hypothesis.

    Attributes
    ----------
    effects : tuple of str
    names : list of str
        Reported parameters (log-scales as ``log_<scale>[group]``, effect
        parameters by name).
    values, cov : ndarray
        Their values and covariance (inflated by the residual variance
        ratio when above one).
    chi2 : float
        Squared norm of the whitened residual (-2 log L + const).
    n, n_params : int
        Number of residual terms and of fitted parameters (all of them).
    p : dict
        Parameter values by internal name (for restarts).
    ics : ndarray
        (R, 6) initial conditions (x0, z0, th0, vx0, vz0, vth0).
    pred : list of dict
        Per run: predicted ``F_z``, ``T_y`` (N, N m) and pose at the frames.
    wres : list of dict
        Per run and channel: whitened residual (unit variance under the
        noise model).
    substeps : int
        RK4 substeps (0 for the exact linear solution).
    converged : bool
        The Levenberg-Marquardt solver met a stopping criterion (uq/calibrate/solver.py);
        False for a stall at its iteration limit or a step no damping could make succeed.
    stop : str
        Why it stopped (``solver.STOP_REASONS``; ``"none"``: nothing to fit).
    """

    effects: tuple[str, ...]
    names: list[str]
    values: np.ndarray
    cov: np.ndarray
    chi2: float
    n: int
    n_params: int
    p: dict
    ics: np.ndarray
    pred: list[dict] = field(default_factory=list)
    wres: list[dict] = field(default_factory=list)
    substeps: int = 0
    nfev: int = 0
    converged: bool = True
    stop: str = "none"
    jac: np.ndarray | None = field(default=None, repr=False)  # residual Jacobian (all params)
    #: column of ``jac`` of each reported parameter (``names``)
    jac_cols: list[int] | None = field(default=None, repr=False)
    #: the residual at the fit (rows of ``jac``)
    resid: np.ndarray | None = field(default=None, repr=False)
    #: unit of each reported parameter's ``jac`` column (``cov = units C units``; None: 1)
    jac_units: np.ndarray | None = field(default=None, repr=False)
    #: shape parameters held at a value, not fitted (the data cannot fix them)
    held: dict = field(default_factory=dict)

    def se(self, name: str) -> float:
        if name in self.held:
            return 0.0
        j = self.names.index(name)
        return float(np.sqrt(max(self.cov[j, j], 0.0)))

    def start(self) -> dict:
        """A start for another fit: the values, the initial conditions and the held ones."""
        return {**self.p, "ics": self.ics, "held": dict(self.held)}

    def value(self, name: str) -> float:
        if name in self.held:
            return float(self.held[name])
        return float(self.values[self.names.index(name)])

    @property
    def bic(self) -> float:
        return self.chi2 + self.n_params * np.log(self.n)
