"""Result objects of the exact transient: statistics and time histories.

Both keep full-rank arrays (case axis first) and squeeze on access when the
input was a single case (one design, one set of mass properties, one set of
conditions), the python-control way: ``simulate(JointDesign.nominal()).peak()``
is a float, ``simulate(designs).peak()`` an (N,) array. ``len()`` gives the
number of cases and ``result[i]`` one case (squeezed). Plotting is kept apart
from computation: plotly is imported only by the ``plot`` methods.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import _layout as L
from .chi import DOFS

__all__ = ["LOADS", "B_LC", "UNITS", "TransientResult", "TimeHistory"]

#: Load names matching :data:`model.chi.DOFS`.
LOADS = ("F_x", "F_y", "F_z", "T_x", "T_y", "T_z")
#: Load-cell spacing of the bench, Eq. 20 [m].
B_LC = 0.138
#: Units of every signal name.
UNITS = {
    "F_x": "N",
    "F_y": "N",
    "F_z": "N",
    "T_x": "N m",
    "T_y": "N m",
    "T_z": "N m",
    "x": "m",
    "y": "m",
    "z": "m",
    "phi": "rad",
    "theta": "rad",
    "psi": "rad",
    "F_ch0": "N",
    "F_ch1": "N",
}


def _case(a: np.ndarray, squeeze: bool):
    """Drop the case axis of a single case; 0-d results become Python scalars."""
    if not squeeze:
        return a
    v = a[0]
    return v.item() if np.ndim(v) == 0 else v


@dataclass(frozen=True)
class TransientResult:
    """Exact transient statistics of N docked-chaser cases.

    Attributes
    ----------
    dofs : tuple of str
        DoF names (subset of x, y, z, phi, theta, psi); columns of every
        per-DoF statistic.
    fidelity : str
    envelope_fractions : tuple of float
        The p of the envelope times t_p (t_50 %, t_10 %).
    data : ndarray (N, n, ENVELOPE + P)
        The kernels' output structure (:mod:`model._layout`), full rank.
    speeds : ndarray (N,)
        v_i of Eq. 21 [m/s].
    flags : ndarray of bool (N,)
        Design outside Table 1.
    squeeze : bool
        Drop the case axis on access (one case in).

    The statistics, as properties ((N, n), or (n,) squeezed): ``peak_load``
    (max over t >= 0 of |load| [N or N m], Eq. 4 reactions), ``peak_time``
    [s] (inf if approached only as t -> inf), ``first_peak`` and
    ``first_time`` (the first local maximum of |load|, the initial load
    peak), ``initial_load`` (at t = 0+), ``envelope_times`` ((N, n, P): time
    after which the load's modal envelope stays below each fraction of the
    transient peak), ``peak_deflection`` [m or rad], ``frequencies``
    (undamped natural frequencies of the docked system, ascending [Hz]),
    ``damping_ratios`` (in the order of ``frequencies``), ``contact_velocity``
    and ``extrapolated``.
    """

    dofs: tuple[str, ...]
    fidelity: str
    envelope_fractions: tuple[float, ...]
    data: np.ndarray
    speeds: np.ndarray
    flags: np.ndarray
    squeeze: bool = False

    # -- container protocol ---------------------------------------------
    def __len__(self) -> int:
        return int(self.data.shape[0])

    def __getitem__(self, i) -> TransientResult:
        """One case (``result[3]``, squeezed) or several (``result[2:5]``, a mask)."""
        if isinstance(i, (int, np.integer)):
            n = len(self)
            if not -n <= i < n:
                raise IndexError(f"case {i} out of range for {n} cases")
            sl = slice(int(i) % n, int(i) % n + 1)
            return replace(
                self, data=self.data[sl], speeds=self.speeds[sl], flags=self.flags[sl], squeeze=True
            )
        return replace(
            self, data=self.data[i], speeds=self.speeds[i], flags=self.flags[i], squeeze=False
        )

    # -- statistics -----------------------------------------------------
    def _stat(self, col: int):
        return _case(self.data[:, :, col], self.squeeze)

    peak_load = property(lambda self: self._stat(L.PEAK), doc="Peak |load| per DoF.")
    peak_time = property(lambda self: self._stat(L.T_PEAK), doc="Time of the peak [s].")
    first_peak = property(lambda self: self._stat(L.FIRST), doc="First local max of |load|.")
    first_time = property(lambda self: self._stat(L.T_FIRST), doc="Time of the first peak [s].")
    initial_load = property(lambda self: self._stat(L.INITIAL), doc="Load at t = 0+.")
    peak_deflection = property(lambda self: self._stat(L.DEFLECTION), doc="Peak |q| per DoF.")
    frequencies = property(lambda self: self._stat(L.FREQUENCY), doc="Natural frequencies [Hz].")
    damping_ratios = property(lambda self: self._stat(L.DAMPING), doc="Modal damping ratios.")

    @property
    def envelope_times(self):
        """t_p per DoF and fraction, (N, n, P) or (n, P)."""
        return _case(self.data[:, :, L.ENVELOPE :], self.squeeze)

    @property
    def contact_velocity(self):
        """v_i of Eq. 21 [m/s], (N,) or a float."""
        return _case(self.speeds, self.squeeze)

    @property
    def extrapolated(self):
        """Design outside Table 1, (N,) or a bool."""
        return _case(self.flags, self.squeeze)

    def _col(self, load: str) -> int:
        names = [LOADS[DOFS.index(d)] for d in self.dofs]
        if load in names:
            return names.index(load)
        if load in self.dofs:
            return self.dofs.index(load)
        raise KeyError(f"{load!r} is not in this result; available: {names} / {self.dofs}")

    def _per_case(self, col: int, load: str) -> np.ndarray:
        return self.data[:, self._col(load), col]

    def peak(self, load: str = "F_z"):
        """Peak |load| over t >= 0, e.g. ``peak("T_y")``: (N,) or a float."""
        return _case(self._per_case(L.PEAK, load), self.squeeze)

    def normalised_peak(self, load: str = "F_z"):
        """Eq. 21: peak |load| / v_i [N s/m or N m s/m]."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return _case(self._per_case(L.PEAK, load) / self.speeds, self.squeeze)

    def normalised_first_peak(self, load: str = "F_z"):
        """Eq. 21: initial-peak |load| / v_i."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return _case(self._per_case(L.FIRST, load) / self.speeds, self.squeeze)

    def envelope_time(self, load: str = "F_z", fraction: float = 0.5):
        """t_p for ``fraction`` p (one of :attr:`envelope_fractions`) [s]."""
        if fraction not in self.envelope_fractions:
            raise KeyError(f"fraction {fraction} not computed; have {self.envelope_fractions}")
        col = L.ENVELOPE + self.envelope_fractions.index(fraction)
        return _case(self._per_case(col, load), self.squeeze)

    def deflection(self, dof: str):
        """Peak |deflection| of ``dof`` [m or rad]."""
        if dof not in self.dofs:
            raise KeyError(f"{dof!r} is not in this result; available: {self.dofs}")
        return _case(self.data[:, self.dofs.index(dof), L.DEFLECTION], self.squeeze)

    def _defl(self, dof: str) -> np.ndarray:
        return self.data[:, self.dofs.index(dof), L.DEFLECTION]

    @property
    def lateral_deflection(self):
        """Peak lateral deflection at CJ [m]; in 6 DoF the bound hypot(|x|max, |y|max)."""
        v = np.hypot(self._defl("x"), self._defl("y")) if "y" in self.dofs else self._defl("x")
        return _case(v, self.squeeze)

    @property
    def axial_deflection(self):
        """Peak axial deflection at CJ [m]."""
        return _case(self._defl("z"), self.squeeze)

    @property
    def angular_deflection(self):
        """Peak bending (tilt) deflection [rad]; in 6 DoF the bound hypot(|phi|, |theta|)."""
        if "phi" in self.dofs:
            v = np.hypot(self._defl("phi"), self._defl("theta"))
        else:
            v = self._defl("theta")
        return _case(v, self.squeeze)

    # -- conversions ----------------------------------------------------
    def plot(self, x: str = "peak_F_z_hat", y: str = "peak_T_y_hat"):
        """A plotly scatter of two columns of :meth:`to_pandas` over the cases."""
        import plotly.graph_objects as go

        df = self.to_pandas()
        fig = go.Figure(go.Scatter(x=df[x], y=df[y], mode="markers"))
        fig.update_layout(xaxis_title=x, yaxis_title=y)
        return fig

    def to_pandas(self):
        """One row per case, one column per statistic and DoF."""
        import pandas as pd

        D = self.data
        cols: dict[str, np.ndarray] = {}
        for j, d in enumerate(self.dofs):
            name = LOADS[DOFS.index(d)]
            cols[f"peak_{name}"] = D[:, j, L.PEAK]
            cols[f"peak_{name}_hat"] = D[:, j, L.PEAK] / self.speeds
            cols[f"first_{name}"] = D[:, j, L.FIRST]
            cols[f"t_peak_{name}"] = D[:, j, L.T_PEAK]
            for p, frac in enumerate(self.envelope_fractions):
                cols[f"t{round(100 * frac)}_{name}"] = D[:, j, L.ENVELOPE + p]
            cols[f"peak_{d}"] = D[:, j, L.DEFLECTION]
        for j in range(len(self.dofs)):
            cols[f"f{j + 1}_Hz"] = D[:, j, L.FREQUENCY]
            cols[f"zeta{j + 1}"] = D[:, j, L.DAMPING]
        cols["v_i"] = self.speeds
        cols["extrapolated"] = self.flags
        return pd.DataFrame(cols)


@dataclass(frozen=True)
class TimeHistory:
    """Time histories of N cases on a common time grid.

    Attributes
    ----------
    t : (T,) [s]
    dofs : tuple of str
    q, qd, loads : (N, n, T)
        Joint deflections [m, rad], their rates and the joint loads per DoF
        [N, N m] (Eq. 4), full rank; the properties ``deflection``,
        ``velocity`` and ``load`` drop the case axis for a single case.
    b_lc : float
        Load-cell spacing of Eq. 20 [m].
    squeeze : bool
    """

    t: np.ndarray
    dofs: tuple[str, ...]
    q: np.ndarray
    qd: np.ndarray
    loads: np.ndarray
    b_lc: float = B_LC
    squeeze: bool = False

    def __len__(self) -> int:
        return int(self.q.shape[0])

    def __getitem__(self, i) -> TimeHistory:
        """One case (squeezed) or several."""
        if isinstance(i, (int, np.integer)):
            sl = slice(int(i) % len(self), int(i) % len(self) + 1)
            return replace(self, q=self.q[sl], qd=self.qd[sl], loads=self.loads[sl], squeeze=True)
        return replace(self, q=self.q[i], qd=self.qd[i], loads=self.loads[i], squeeze=False)

    deflection = property(lambda self: _case(self.q, self.squeeze), doc="Deflections.")
    velocity = property(lambda self: _case(self.qd, self.squeeze), doc="Deflection rates.")
    load = property(lambda self: _case(self.loads, self.squeeze), doc="Joint loads (Eq. 4).")

    def _signal(self, name: str) -> np.ndarray:
        names = [LOADS[DOFS.index(d)] for d in self.dofs]
        if name in names:
            return self.loads[:, names.index(name)]
        if name in self.dofs:
            return self.q[:, self.dofs.index(name)]
        if name in ("F_ch0", "F_ch1"):
            Fz, Ty = self._signal("F_z"), self._signal("T_y")
            sign = 1.0 if name == "F_ch0" else -1.0
            # Eq. 20 inverted: F_z = F0 + F1, T_y = b/2 (F0 - F1)
            return 0.5 * Fz + sign * Ty / self.b_lc
        raise KeyError(f"unknown signal {name!r}; have {names + list(self.dofs)} and F_ch0/F_ch1")

    def signal(self, name: str):
        """A load (``F_z``, ``T_y``...), a deflection (``z``...) or a load-cell
        channel (``F_ch0``, ``F_ch1``, Eq. 20 inverted): (N, T), or (T,) squeezed."""
        return _case(self._signal(name), self.squeeze)

    def plot(self, signals=("F_z", "T_y"), cases=None, labels=None):
        """A plotly figure of ``signals`` against time, one subplot each."""
        from plotly.subplots import make_subplots

        cases = range(len(self)) if cases is None else cases
        fig = make_subplots(rows=len(signals), cols=1, shared_xaxes=True)
        for r, name in enumerate(signals, start=1):
            y = self._signal(name)
            for i in cases:
                label = labels[i] if labels else f"case {i}"
                fig.add_scatter(
                    x=self.t, y=y[i], mode="lines", name=f"{label}: {name}", row=r, col=1
                )
            fig.update_yaxes(title_text=f"{name} [{UNITS.get(name, '')}]", row=r, col=1)
        fig.update_xaxes(title_text="time after latch [s]", row=len(signals), col=1)
        return fig

    def to_pandas(self, case: int = 0):
        """Long table of one case: t_s and every load, deflection and channel."""
        import pandas as pd

        d = {"t_s": self.t}
        names = [LOADS[DOFS.index(x)] for x in self.dofs]
        for j, nm in enumerate(names):
            d[nm] = self.loads[case, j]
        for j, nm in enumerate(self.dofs):
            d[nm] = self.q[case, j]
        if "F_z" in names and "T_y" in names:
            d["F_ch0"] = self._signal("F_ch0")[case]
            d["F_ch1"] = self._signal("F_ch1")[case]
        return pd.DataFrame(d)
