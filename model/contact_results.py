"""Results of the soft-docking phase: :class:`CaptureResult` and :class:`ContactHistory`.

Returned by :func:`model.capture` (:mod:`model.contact`, which re-exports both,
as do ``model``); split from the driver as :mod:`model.results` is from
:mod:`model.simulate`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from .conditions import Conditions
from .mass import MassProperties
from .results import B_LC, TransientResult

__all__ = ["CaptureResult", "ContactHistory"]

_LOADS = ("F_x", "F_z", "T_y")


@dataclass(frozen=True)
class ContactHistory:
    """Histories of N cases on a uniform grid from the start pose (NaN after the end).

    Attributes
    ----------
    t : (T,) [s] time from the start pose.
    data : (N, 19, T) channels: the 12 states (chaser X, Z, phi, drogue x, z,
        theta, then velocities), F_x, F_z, T_y (joint loads on the stator,
        Eq. 4), total normal contact force, mechanical energy, tip centre x, z
        in the drogue frame.
    """

    t: np.ndarray
    data: np.ndarray
    b_lc: float = B_LC

    CHANNELS = (
        "X",
        "Z",
        "phi",
        "x",
        "z",
        "theta",
        "X_dot",
        "Z_dot",
        "phi_dot",
        "x_dot",
        "z_dot",
        "theta_dot",
        "F_x",
        "F_z",
        "T_y",
        "F_contact",
        "energy",
        "tip_x",
        "tip_z",
    )

    def __len__(self) -> int:
        return int(self.data.shape[0])

    def signal(self, name: str) -> np.ndarray:
        """A channel (N, T), or a load-cell channel by Eq. 20 (``F_ch0``, ``F_ch1``)."""
        if name in ("F_ch0", "F_ch1"):
            s = 1.0 if name == "F_ch0" else -1.0
            return 0.5 * self.signal("F_z") + s * self.signal("T_y") / self.b_lc
        if name not in self.CHANNELS:
            raise KeyError(f"unknown signal {name!r}; have {self.CHANNELS} and F_ch0/F_ch1")
        return self.data[:, self.CHANNELS.index(name)]

    def _take(self, idx) -> ContactHistory:
        return ContactHistory(self.t, self.data[idx], self.b_lc)

    def to_pandas(self, case: int = 0):
        """Long table of one case: t_s, every channel and the two load cells."""
        import pandas as pd

        d = {"t_s": self.t}
        for j, n in enumerate(self.CHANNELS):
            d[n] = self.data[case, j]
        d["F_ch0"] = self.signal("F_ch0")[case]
        d["F_ch1"] = self.signal("F_ch1")[case]
        return pd.DataFrame(d)


@dataclass(frozen=True)
class CaptureResult:
    """Outcome of N soft-docking cases (scalars when squeezed to one case).

    Attributes
    ----------
    captured : bool (N,)
    outcome : str (N,) one of :data:`model.contact.OUTCOMES`.
    n_contacts : int (N,)
        Contact episodes: intervals with any contact penetration, separated
        by free flight of at least ``episode_gap``.
    peak_contact_force : (N,)
        Largest normal force of a single contact [N].
    latch_time : (N,)
        Time from first contact to latch [s] (NaN if not captured).
    latch_conditions : Conditions or None
        State handed to :func:`model.simulate`, one row per captured case
        (in case order; ``captured_index`` maps them).
    latch_mass : MassProperties or None
        The combined body (chaser + drogue) at latch, same rows.
    post_latch : TransientResult or None
        ``simulate(..., fidelity="rigid-body")`` of the captured cases.
    contact_velocity : (N,)
        v_i of Eq. 21: closing speed of the tip at first contact [m/s].
    first_contact_time : (N,)
        From the start pose [s] (NaN if never touched).
    max_penetration : (N,) [m]
    max_simultaneous : int (N,)
        Largest number of simultaneous contacts (2: a double contact).
    min_closing_speed : (N,)
        Smallest z velocity of the chaser's CM after first contact [m/s];
        negative when the chaser bounced back (a rebound).
    contact_peak : (N, 3)
        Peak |F_x|, |F_z|, |T_y| on the stator from first contact to the end
        of the contact phase [N, N m].
    contact_first : (N, 3)
        The initial peak of Eq. 21: the largest |load| from first contact to
        the onset of the second contact episode (or the end).
    end_time : (N,) [s] from the start pose.
    end_state : (N, 12)
        State at the end of the contact phase (at latch, before the plastic
        latch, for captured cases): chaser CM X, Z, angle, drogue deflection
        x, z, theta, then the six velocities (joint frame, SI).
    n_steps : (N,) accepted integrator steps.
    captured_index : (M,) indices of the captured cases.
    histories : ContactHistory or None
    """

    captured: np.ndarray
    outcome: np.ndarray
    n_contacts: np.ndarray
    peak_contact_force: np.ndarray
    latch_time: np.ndarray
    latch_conditions: Conditions | None
    latch_mass: MassProperties | None
    post_latch: TransientResult | None
    contact_velocity: np.ndarray
    first_contact_time: np.ndarray
    max_penetration: np.ndarray
    max_simultaneous: np.ndarray
    min_closing_speed: np.ndarray
    contact_peak: np.ndarray
    contact_first: np.ndarray
    end_time: np.ndarray
    end_state: np.ndarray
    n_steps: np.ndarray
    captured_index: np.ndarray
    histories: ContactHistory | None = None
    squeezed: bool = False

    def __len__(self) -> int:
        return 1 if self.squeezed else int(np.asarray(self.captured).shape[0])

    @staticmethod
    def _col(load: str) -> int:
        if load not in _LOADS:
            raise KeyError(f"{load!r} is not a contact-phase load; available: {_LOADS}")
        return _LOADS.index(load)

    def peak(self, load: str = "F_z", phase: str = "contact"):
        """Peak |load| on the stator: ``phase="contact"`` (first contact to
        latch or exit) or ``"all"`` (also the post-latch ringing of the
        captured cases)."""
        v = np.asarray(self.contact_peak)[..., self._col(load)]
        if phase == "contact":
            return v
        if phase != "all":
            raise ValueError(f"phase = {phase!r}; allowed: ('contact', 'all')")
        if self.post_latch is None:
            return v
        post = self.post_latch.peak(load)
        v = np.array(v, float, copy=True).reshape(-1)
        idx = np.atleast_1d(self.captured_index)
        v[idx] = np.maximum(v[idx], post)
        return v[0] if self.squeezed else v

    @property
    def rebound(self):
        """True where the chaser bounced back (its CM's z velocity went negative)."""
        return np.asarray(self.min_closing_speed) < 0.0

    def normalised_peak(self, load: str = "F_z", phase: str = "contact"):
        """Eq. 21: peak |load| / v_i [N s/m, N m s/m]."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.peak(load, phase) / self.contact_velocity

    def first_peak(self, load: str = "F_z"):
        """Initial peak |load|: largest from first contact to the second contact episode."""
        return np.asarray(self.contact_first)[..., self._col(load)]

    def normalised_first_peak(self, load: str = "F_z"):
        """Eq. 21: initial peak / v_i."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.first_peak(load) / self.contact_velocity

    def __getitem__(self, i: int) -> CaptureResult:
        if self.squeezed:
            if i in (0, -1):
                return self
            raise IndexError(i)
        n = len(self)
        i = int(i)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError(f"case {i} out of range for {n} cases")
        return _take(self, i)

    def to_pandas(self):
        """One row per case."""
        import pandas as pd

        a = lambda x: np.atleast_1d(np.asarray(x))  # noqa: E731
        cols = {
            "captured": a(self.captured),
            "outcome": a(self.outcome),
            "n_contacts": a(self.n_contacts),
            "peak_contact_force": a(self.peak_contact_force),
            "latch_time": a(self.latch_time),
            "v_i": a(self.contact_velocity),
            "max_penetration": a(self.max_penetration),
            "max_simultaneous": a(self.max_simultaneous),
            "rebound": a(self.rebound),
        }
        cp = np.atleast_2d(self.contact_peak)
        cf = np.atleast_2d(self.contact_first)
        v = a(self.contact_velocity)
        for j, L in enumerate(_LOADS):
            cols[f"peak_{L}"] = cp[:, j]
            cols[f"first_{L}"] = cf[:, j]
            with np.errstate(divide="ignore", invalid="ignore"):
                cols[f"peak_{L}_hat"] = cp[:, j] / v
                cols[f"first_{L}_hat"] = cf[:, j] / v
        return pd.DataFrame(cols)


def _slice_dc(obj, idx, n):
    """Slice every array field with a leading axis of length n."""
    ch = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, np.ndarray) and v.ndim and v.shape[0] == n:
            ch[f.name] = v[idx]
    return replace(obj, **ch)


def _take(res: CaptureResult, i: int) -> CaptureResult:
    n = len(res)
    pos = np.flatnonzero(res.captured_index == i)
    lc = lm = pl = None
    if pos.size:
        m = len(res.captured_index)
        j = int(pos[0])
        lc = Conditions(*(getattr(res.latch_conditions, f.name)[j] for f in fields(Conditions)))
        lm = MassProperties(
            res.latch_mass.mass[j],
            res.latch_mass.inertia_cm[j],
            res.latch_mass.cm[j],
            res.latch_mass.name,
        )
        if res.post_latch is not None:
            pl = _slice_dc(res.post_latch, slice(j, j + 1), m)
    d = {}
    for f in fields(res):
        v = getattr(res, f.name)
        if f.name in ("latch_conditions", "latch_mass", "post_latch"):
            continue
        if f.name == "histories":
            d[f.name] = None if v is None else v._take(slice(i, i + 1))
        elif f.name == "captured_index":
            d[f.name] = np.array([0]) if pos.size else np.array([], int)
        elif isinstance(v, np.ndarray) and v.ndim and v.shape[0] == n:
            d[f.name] = v[i]
    return CaptureResult(latch_conditions=lc, latch_mass=lm, post_latch=pl, squeezed=True, **d)
