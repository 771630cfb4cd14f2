"""Exact transient response of the docked chaser after hard docking.

After latch the chaser (with joint part B) moves on the joint's springs and
dampers against the fixed target (Sec. 4.2). Two fidelity levels share one
set of inputs:

``"paper"``
    The decoupled model of Sec. 3 (Eq. 2-4): every DoF is its own
    mass-spring-damper with the masses ``m, m, m, I_x^CJ, I_y^CJ, I_z^CJ``.
``"rigid-body"``
    The chaser is a rigid body whose CM is offset from the joint centre CJ;
    the joint's springs and dampers act at CJ, and the full 6x6 mass matrix
    about CJ (see :meth:`model.mass.MassProperties.mass_matrix`) couples the
    lateral translations with the rotations -- the roto-translation of
    Sec. 4.1 (erratum E7).

``dofs="planar"`` keeps x, z, theta (the bench of Sec. 5.1 and the
Simscape model of Sec. 4.2); ``dofs="6dof"`` keeps all six.

Both are solved exactly: uncoupled DoFs in closed form, coupled blocks by
eigen-decomposition of their state matrix (complex modes, so non-proportional
damping is exact), peaks located at the roots of the signal's derivative.
No time stepping is involved; :mod:`model.reference` integrates the same
equations with ``scipy.integrate.solve_ivp`` for the tests.

Sign conventions: q is the deflection of B relative to A at CJ in the joint
frame; the load on the stator is the joint's reaction ``k q + c q'`` per DoF
(Eq. 4), F_x, F_y, F_z, T_x, T_y, T_z for x, y, z, phi, theta, psi.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse.csgraph import connected_components

from . import _kernels
from .chi import _K_PSI_SCALE, DOFS, K0, Stiffness, stiffness
from .damping import KCPreset, LossFactor, damping
from .design import as_design_array
from .mass import MassProperties

__all__ = [
    "FIDELITIES",
    "DOF_SETS",
    "LOADS",
    "Conditions",
    "TransientResult",
    "TimeHistory",
    "simulate",
    "simulate_chunks",
    "time_response",
    "B_LC",
]

FIDELITIES = ("paper", "rigid-body")
DOF_SETS = {"planar": (0, 2, 4), "6dof": (0, 1, 2, 3, 4, 5)}
#: Load names matching :data:`model.chi.DOFS`.
LOADS = ("F_x", "F_y", "F_z", "T_x", "T_y", "T_z")
#: Load-cell spacing of the bench, Eq. 20 [m].
B_LC = 0.138
_UNITS = {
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


@dataclass(frozen=True)
class Conditions:
    """Initial state at latch and constant loads.

    Parameters
    ----------
    velocity : array (6,) or (N, 6)
        Initial joint velocities (x, y, z, phi, theta, psi) [m/s, rad/s].
    displacement : array (6,) or (N, 6)
        Initial joint deflections [m, rad]; Sec. 4.2 starts from zero.
    force : array (3,) or (N, 3)
        Constant force on the chaser at its CM after latch [N] (e.g. the
        76 mN fan thrust of Sec. 5.1).
    torque : array (3,) or (N, 3)
        Constant torque on the chaser [N m].
    """

    velocity: np.ndarray = field(
        default_factory=lambda: np.array([0.005, 0.0, 0.012, 0.0, np.deg2rad(23.0), 0.0])
    )
    displacement: np.ndarray = field(default_factory=lambda: np.zeros(6))
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    torque: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        for name, width in (("velocity", 6), ("displacement", 6), ("force", 3), ("torque", 3)):
            v = np.asarray(getattr(self, name), float)
            if v.shape[-1:] != (width,) or v.ndim > 2:
                raise ValueError(f"conditions.{name} must have shape ({width},) or (N, {width})")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"conditions.{name} must be finite, got {v!r}")
            object.__setattr__(self, name, v)

    @classmethod
    def eq18(cls) -> Conditions:
        """Eq. 18: x' = 5 mm/s, z' = 12 mm/s, theta' = 23 deg/s, zero deflection."""
        return cls()

    @property
    def contact_velocity(self) -> np.ndarray:
        """v_i of Eq. 21: magnitude of the translational velocity at CJ [m/s]."""
        return np.linalg.norm(np.atleast_2d(self.velocity)[:, :3], axis=-1)


# ----------------------------------------------------------------------------
# assembly


@dataclass
class _System:
    """Batched linear system restricted to one DoF set."""

    sel: tuple[int, ...]
    M: np.ndarray  # (N, n, n)
    k: np.ndarray  # (N, n)
    c: np.ndarray  # (N, n)
    q0: np.ndarray  # (N, n)
    v0: np.ndarray  # (N, n)
    Q: np.ndarray  # (N, n) generalised constant load
    v_i: np.ndarray  # (N,)
    extrapolated: np.ndarray  # (N,)
    blocks: list[np.ndarray]
    # the same inputs without broadcasting (1 or N rows), for the kernels
    M_rows: np.ndarray | None = None
    Mdiag: np.ndarray | None = None
    k_rows: np.ndarray | None = None
    c_rows: np.ndarray | None = None
    q0_rows: np.ndarray | None = None
    v0_rows: np.ndarray | None = None
    Q_rows: np.ndarray | None = None


def _rows(a: np.ndarray, n: int, name: str) -> np.ndarray:
    a = np.asarray(a, float)
    if a.ndim == 0 or a.shape[0] in (1, n):
        return np.broadcast_to(a, (n,) + a.shape[1:]) if a.ndim else np.full(n, float(a))
    raise ValueError(f"{name} has {a.shape[0]} rows; expected 1 or {n}")


def _assemble(k_in, mass, conditions, fidelity, dofs, c_in, loss_factor) -> _System:
    if fidelity not in FIDELITIES:
        raise ValueError(f"fidelity = {fidelity!r}; allowed: {FIDELITIES}")
    if dofs not in DOF_SETS:
        raise ValueError(f"dofs = {dofs!r}; allowed: {tuple(DOF_SETS)}")
    mass = MassProperties.fem_mockup() if mass is None else mass
    conditions = Conditions() if conditions is None else conditions
    preset_c = None
    if isinstance(k_in, KCPreset):
        preset_c = k_in.c6()[None, :]
        k6 = k_in.k6()[None, :]
        extrap = np.zeros(1, bool)
    else:
        if not isinstance(k_in, Stiffness):
            k_in = stiffness(k_in)
        k6 = k_in.as_array()
        extrap = np.asarray(k_in.extrapolated, bool)
    Mfull = np.atleast_3d(mass.mass_matrix())
    if Mfull.ndim == 2:
        Mfull = Mfull[None]
    Mfull = Mfull.reshape(-1, 6, 6)
    m6 = mass.modal_masses().reshape(-1, 6)
    vel = np.atleast_2d(conditions.velocity)
    disp = np.atleast_2d(conditions.displacement)
    force = np.atleast_2d(conditions.force)
    torque = np.atleast_2d(conditions.torque)
    cm = np.atleast_2d(mass.cm)
    m6 = np.atleast_2d(m6)
    sizes = [len(k6), len(Mfull), len(vel), len(disp), len(force), len(torque), len(cm)]
    if c_in is not None:
        c6 = np.atleast_2d(np.asarray(c_in, float))
        if c6.shape[-1] != 6:
            raise ValueError(f"damping must have 6 columns {DOFS}, got shape {c6.shape}")
        if not np.all(np.isfinite(c6)) or np.any(c6 < 0):
            raise ValueError("every damping coefficient must be finite and >= 0")
        sizes.append(len(c6))
    N = max(sizes)
    bad = [s for s in sizes if s not in (1, N)]
    if bad:
        raise ValueError(f"inputs have incompatible batch sizes {sizes}; each must be 1 or {N}")
    sel = DOF_SETS[dofs]
    ix = np.array(sel)
    if c_in is None and preset_c is not None:
        c6 = preset_c
    c_sel = None
    if c_in is None and preset_c is None:  # Eq. 8, for the selected DoFs only
        c_sel = damping(k6[:, ix], m6[:, ix], loss_factor)
    M = Mfull[:, ix][:, :, ix]  # (1 or N, n, n), selected before broadcasting
    if fidelity == "paper":
        M = M * np.eye(len(sel))
    # connected components of the coupling pattern over the whole batch
    dg = np.abs(np.einsum("nii->ni", M))
    off = np.abs(M) > 1e-12 * np.sqrt(dg[:, :, None] * dg[:, None, :])
    ncomp, labels = connected_components(off.any(axis=0), directed=False)
    blocks = [np.flatnonzero(labels == b) for b in range(ncomp)]
    Q6 = np.concatenate(
        np.broadcast_arrays(force, torque + np.cross(cm, force)), axis=1
    )  # generalised load at CJ: force, and torque plus the force's moment about CJ
    rows = {
        "M_rows": np.ascontiguousarray(M),
        "Mdiag": np.ascontiguousarray(dg),
        "k_rows": np.ascontiguousarray(k6[:, ix]),
        "c_rows": np.ascontiguousarray(c6[:, ix] if c_sel is None else c_sel),
        "q0_rows": np.ascontiguousarray(disp[:, ix]),
        "v0_rows": np.ascontiguousarray(vel[:, ix]),
        "Q_rows": np.ascontiguousarray(Q6[:, ix]),
    }
    n = len(sel)
    return _System(
        sel=sel,
        M=np.broadcast_to(M, (N, n, n)),
        k=np.broadcast_to(rows["k_rows"], (N, n)),
        c=np.broadcast_to(rows["c_rows"], (N, n)),
        q0=np.broadcast_to(rows["q0_rows"], (N, n)),
        v0=np.broadcast_to(rows["v0_rows"], (N, n)),
        Q=np.broadcast_to(rows["Q_rows"], (N, n)),
        v_i=np.broadcast_to(np.linalg.norm(vel[:, :3], axis=1), (N,)),
        extrapolated=np.broadcast_to(extrap, (N,)).copy(),
        blocks=blocks,
        **rows,
    )


def _modes(sys: _System, idx: np.ndarray):
    """Eigen-decomposition of one coupled block: eigenvalues, residues, weights.

    Returns lam (N, 2n), load residues (N, n, 2n), deflection residues
    (N, n, 2n), weights (N, 2n) and the steady deflections (N, n).
    """
    k, c = sys.k[:, idx], sys.c[:, idx]
    n = k.shape[1]
    lam, V = np.linalg.eig(_state_matrix(sys, idx))
    lam = lam.astype(complex)
    V = V.astype(complex)
    qss = sys.Q[:, idx] / k
    x0 = np.concatenate([sys.q0[:, idx] - qss, sys.v0[:, idx]], axis=1).astype(complex)
    a = np.linalg.solve(V, x0[:, :, None])[:, :, 0]
    Rq = V[:, :n, :] * a[:, None, :]
    Rv = V[:, n:, :] * a[:, None, :]
    Rf = k[:, :, None] * Rq + c[:, :, None] * Rv
    tol = 1e-9 * np.abs(lam)
    wgt = np.where(lam.imag > tol, 2.0, np.where(lam.imag < -tol, 0.0, 1.0))
    return lam, Rf, Rq, wgt, qss


# ----------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class TransientResult:
    """Exact transient statistics of N docked-chaser cases.

    Arrays with a DoF axis are (N, n) with columns in :attr:`dofs` order.

    Attributes
    ----------
    dofs : tuple of str
        DoF names (subset of x, y, z, phi, theta, psi).
    fidelity : str
    peak_load : (N, n)
        max over t >= 0 of |load| [N or N m] (Eq. 4 reactions).
    peak_time : (N, n)
        Time of the peak [s] (inf if approached only as t -> inf).
    first_peak : (N, n)
        The first local maximum of |load| in time (the initial load peak).
    initial_load : (N, n)
        Load at t = 0+.
    envelope_fractions : tuple of float
    envelope_times : (N, n, P)
        Time after which the load's modal envelope stays below each fraction
        of the transient peak [s] (t_50 %, t_10 %).
    peak_deflection : (N, n)
        max |q| per DoF [m or rad].
    frequencies : (N, n)
        Undamped natural frequencies of the docked system, ascending [Hz].
    damping_ratios : (N, n)
        Damping ratio of each mode, in the order of ``frequencies``.
    contact_velocity : (N,)
        v_i of Eq. 21 [m/s].
    extrapolated : (N,)
        Design outside Table 1.
    """

    dofs: tuple[str, ...]
    fidelity: str
    peak_load: np.ndarray
    peak_time: np.ndarray
    first_peak: np.ndarray
    first_time: np.ndarray
    initial_load: np.ndarray
    envelope_fractions: tuple[float, ...]
    envelope_times: np.ndarray
    peak_deflection: np.ndarray
    frequencies: np.ndarray
    damping_ratios: np.ndarray
    contact_velocity: np.ndarray
    extrapolated: np.ndarray

    def __len__(self) -> int:
        return int(self.peak_load.shape[0])

    def _col(self, load: str) -> int:
        names = [LOADS[DOFS.index(d)] for d in self.dofs]
        if load in names:
            return names.index(load)
        if load in self.dofs:
            return self.dofs.index(load)
        raise KeyError(f"{load!r} is not in this result; available: {names} / {self.dofs}")

    def peak(self, load: str = "F_z") -> np.ndarray:
        """Peak |load| (N,), e.g. ``peak("T_y")``."""
        return self.peak_load[:, self._col(load)]

    def normalised_peak(self, load: str = "F_z") -> np.ndarray:
        """Eq. 21: peak |load| / v_i (N,) [N s/m or N m s/m]."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.peak(load) / self.contact_velocity

    def normalised_first_peak(self, load: str = "F_z") -> np.ndarray:
        """Eq. 21: initial-peak |load| / v_i (N,)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.first_peak[:, self._col(load)] / self.contact_velocity

    def envelope_time(self, load: str = "F_z", fraction: float = 0.5) -> np.ndarray:
        """t_p for ``fraction`` p (must be one of :attr:`envelope_fractions`)."""
        if fraction not in self.envelope_fractions:
            raise KeyError(f"fraction {fraction} not computed; have {self.envelope_fractions}")
        return self.envelope_times[:, self._col(load), self.envelope_fractions.index(fraction)]

    def deflection(self, dof: str) -> np.ndarray:
        return self.peak_deflection[:, self.dofs.index(dof)]

    @property
    def lateral_deflection(self) -> np.ndarray:
        """Peak lateral deflection at CJ [m]; in 6 DoF the bound hypot(|x|max, |y|max)."""
        if "y" in self.dofs:
            return np.hypot(self.deflection("x"), self.deflection("y"))
        return self.deflection("x")

    @property
    def axial_deflection(self) -> np.ndarray:
        return self.deflection("z")

    @property
    def angular_deflection(self) -> np.ndarray:
        """Peak bending (tilt) deflection [rad]; in 6 DoF the bound hypot(|phi|, |theta|)."""
        if "phi" in self.dofs:
            return np.hypot(self.deflection("phi"), self.deflection("theta"))
        return self.deflection("theta")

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

        cols: dict[str, np.ndarray] = {}
        for j, d in enumerate(self.dofs):
            L = LOADS[DOFS.index(d)]
            cols[f"peak_{L}"] = self.peak_load[:, j]
            cols[f"peak_{L}_hat"] = self.peak_load[:, j] / self.contact_velocity
            cols[f"first_{L}"] = self.first_peak[:, j]
            cols[f"t_peak_{L}"] = self.peak_time[:, j]
            for p, frac in enumerate(self.envelope_fractions):
                cols[f"t{round(100 * frac)}_{L}"] = self.envelope_times[:, j, p]
            cols[f"peak_{d}"] = self.peak_deflection[:, j]
        for j in range(len(self.dofs)):
            cols[f"f{j + 1}_Hz"] = self.frequencies[:, j]
            cols[f"zeta{j + 1}"] = self.damping_ratios[:, j]
        cols["v_i"] = self.contact_velocity
        cols["extrapolated"] = self.extrapolated
        return pd.DataFrame(cols)


def _state_matrix(sys: _System, idx: np.ndarray) -> np.ndarray:
    """State matrix [[0, I], [-M^-1 K, -M^-1 C]] of one block (N, 2n, 2n)."""
    M = sys.M[:, idx][:, :, idx]
    k, c = sys.k[:, idx], sys.c[:, idx]
    N, n = k.shape
    Minv = np.linalg.inv(M)
    A = np.zeros((N, 2 * n, 2 * n))
    A[:, :n, n:] = np.eye(n)
    A[:, n:, :n] = -Minv * k[:, None, :]
    A[:, n:, n:] = -Minv * c[:, None, :]
    return A


def _block_damping(lam: np.ndarray, n: int):
    """(omega_n, zeta) per mode of a coupled block from its 2n eigenvalues.

    A complex pair is one mode, omega_n = |lambda|, zeta = -Re(lambda)/|lambda|.
    Real eigenvalues (overdamped modes) are paired in sorted order, omega_n =
    sqrt(l1 l2), zeta = -(l1 + l2) / (2 omega_n).
    """
    N = lam.shape[0]
    cplx = lam.imag > 1e-9 * np.abs(lam)
    wn = np.empty((N, n))
    zt = np.empty((N, n))
    ok = cplx.sum(axis=1) == n
    if ok.any():
        up = np.where(cplx[ok], lam[ok], np.inf)
        up = np.take_along_axis(up, np.argsort(np.abs(up), axis=1), axis=1)[:, :n]
        wn[ok] = np.abs(up)
        zt[ok] = -up.real / np.abs(up)
    for row in np.flatnonzero(~ok):  # rows with overdamped modes only
        lr = lam[row]
        c = lr[cplx[row]]
        r = np.sort(lr[np.abs(lr.imag) <= 1e-9 * np.abs(lr)].real)
        w = np.concatenate([np.abs(c), np.sqrt(r[0::2] * r[1::2])])
        z = np.concatenate(
            [-c.real / np.abs(c), -(r[0::2] + r[1::2]) / (2 * np.sqrt(r[0::2] * r[1::2]))]
        )
        o = np.argsort(w)
        wn[row], zt[row] = w[o], z[o]
    return wn, zt


def _block_frequencies(sys: _System, idx: np.ndarray, lam: np.ndarray):
    """Undamped natural frequencies [Hz] of one coupled block, ascending (N, nb),
    and the damping ratio of each mode (from the eigenvalues ``lam``) in the
    same order."""
    M = sys.M[:, idx][:, :, idx]
    Li = np.linalg.inv(np.linalg.cholesky(M))
    w2 = np.linalg.eigvalsh(Li * sys.k[:, idx][:, None, :] @ np.swapaxes(Li, 1, 2))
    _, z = _block_damping(lam, len(idx))
    return np.sqrt(np.maximum(w2, 0.0)) / (2 * np.pi), z


def simulate(
    joint,
    mass: MassProperties | None = None,
    conditions: Conditions | None = None,
    *,
    fidelity: str = "paper",
    dofs: str = "planar",
    damping_coefficients=None,
    loss_factor: float | LossFactor = 0.15,
    envelope: tuple[float, ...] = (0.5, 0.1),
    horizon: float = 20.0,
    points_per_period: int = 12,
) -> TransientResult:
    """Exact transient after latch for one or N cases, vectorised.

    Parameters
    ----------
    joint : Stiffness, JointDesign, list of JointDesign, (N, 6) design array, or KCPreset
        The joint: its stiffness (from :func:`model.stiffness` or measured),
        designs to estimate it from, or a printed (k, c) preset (whose
        damping is then used as printed).
    mass : MassProperties, optional
        Default :meth:`MassProperties.fem_mockup`. May carry N samples.
    conditions : Conditions, optional
        Default Eq. 18. May carry N rows.
    fidelity : {"paper", "rigid-body"}
    dofs : {"planar", "6dof"}
    damping_coefficients : array (6,) or (N, 6), optional
        Explicit c per DoF; default Eq. 8 from ``loss_factor`` and Eq. 2 masses.
    loss_factor : float or LossFactor
        eta of Eq. 8 (constant 0.15 by default).
    envelope : tuple of float
        Envelope fractions p for the t_p times (t_50 %, t_10 %).
    horizon : float
        Peak search window [s]; only matters for (nearly) undamped coupled
        systems, whose modal envelope never proves the peak found final.
    points_per_period : int
        Bracketing grid density of the coupled-mode peak search.

    Returns
    -------
    TransientResult
    """
    if (
        fidelity == "paper"
        and damping_coefficients is None
        and not isinstance(joint, (Stiffness, KCPreset))
        and not (isinstance(loss_factor, LossFactor) and loss_factor.frequency_dependent)
    ):
        eta = loss_factor.eta if isinstance(loss_factor, LossFactor) else loss_factor
        return _simulate_paper_designs(joint, mass, conditions, dofs, float(eta), envelope)
    sys = _assemble(joint, mass, conditions, fidelity, dofs, damping_coefficients, loss_factor)
    ps = np.asarray(envelope, float)
    N, n = sys.k.shape
    P = len(ps)
    peak = np.empty((N, n))
    tpk = np.empty((N, n))
    first = np.empty((N, n))
    tfirst = np.empty((N, n))
    init = np.empty((N, n))
    env = np.empty((N, n, P))
    pdef = np.empty((N, n))
    single = np.array([idx[0] for idx in sys.blocks if len(idx) == 1], dtype=np.int64)
    sdof_f = np.empty((N, n))
    sdof_z = np.empty((N, n))
    # outputs written in place by the kernels
    outs = (peak, tpk, first, tfirst, env, pdef, init, sdof_f, sdof_z)
    if single.size:
        _kernels.sdof_stats(
            sys.Mdiag,
            sys.c_rows,
            sys.k_rows,
            sys.q0_rows,
            sys.v0_rows,
            sys.Q_rows,
            single,
            ps,
            *outs,
        )
    for idx in sys.blocks:
        if len(idx) in (2, 3):
            _kernels.block_stats(
                sys.M_rows,
                sys.k_rows,
                sys.c_rows,
                sys.q0_rows,
                sys.v0_rows,
                sys.Q_rows,
                idx.astype(np.int64),
                ps,
                float(horizon),
                int(points_per_period),
                *outs,
            )
        elif len(idx) > 3:  # larger blocks (6-DoF with an off-axis CM): numpy eigen-path
            lam, Rf, Rq, wgt, qss = _modes(sys, idx)
            for jj, j in enumerate(idx):
                o = _kernels.modal_stats(
                    lam,
                    np.ascontiguousarray(Rf[:, jj, :]),
                    wgt,
                    sys.Q[:, j].copy(),
                    ps,
                    float(horizon),
                    int(points_per_period),
                )
                peak[:, j], tpk[:, j], first[:, j], tfirst[:, j] = (
                    o[:, 0],
                    o[:, 1],
                    o[:, 2],
                    o[:, 3],
                )
                init[:, j] = o[:, 4]
                env[:, j, :] = o[:, 5:]
                od = _kernels.modal_stats(
                    lam,
                    np.ascontiguousarray(Rq[:, jj, :]),
                    wgt,
                    qss[:, jj].copy(),
                    ps[:0],
                    float(horizon),
                    int(points_per_period),
                )
                pdef[:, j] = od[:, 0]
            sdof_f[:, idx], sdof_z[:, idx] = _block_frequencies(sys, idx, lam)
    f, zeta = sdof_f, sdof_z
    _kernels.sort_rows_by(f, zeta)
    return _result(
        sys.sel,
        fidelity,
        ps,
        (peak, tpk, first, tfirst, env, pdef, init, f, zeta),
        sys.v_i,
        sys.extrapolated,
    )


def simulate_chunks(designs, chunk_size: int = 1 << 17, **kwargs):
    """Evaluate a large design array in chunks, bounding memory.

    Yields ``(start, TransientResult)`` for consecutive slices of ``designs``
    ((N, 6) array, SI) of at most ``chunk_size`` rows; ``kwargs`` go to
    :func:`simulate` (mass properties and conditions must then be shared by
    every design, i.e. carry a single row). The caller reduces each chunk's
    result (keeps the columns it needs) before asking for the next.
    """
    x = np.asarray(designs, float)
    extrapolate = kwargs.pop("extrapolate", False)
    for start in range(0, len(x), chunk_size):
        part = x[start : start + chunk_size]
        joint = stiffness(part, extrapolate=True) if extrapolate else part
        yield start, simulate(joint, **kwargs)


def _result(sel, fidelity, ps, outs, v_i, extrapolated) -> TransientResult:
    """Wrap the kernels' output arrays (in their ``outs`` order) in a TransientResult."""
    peak, tpk, first, tfirst, env, pdef, init, f, zeta = outs
    return TransientResult(
        dofs=tuple(DOFS[i] for i in sel),
        fidelity=fidelity,
        peak_load=peak,
        peak_time=tpk,
        first_peak=first,
        first_time=tfirst,
        initial_load=init,
        envelope_fractions=tuple(float(p) for p in ps),
        envelope_times=env,
        peak_deflection=pdef,
        frequencies=f,
        damping_ratios=zeta,
        contact_velocity=v_i,
        extrapolated=np.asarray(extrapolated, bool),
    )


def _simulate_paper_designs(joint, mass, conditions, dofs, eta, envelope) -> TransientResult:
    """Fast path of :func:`simulate` for the paper fidelity given designs.

    The chi-estimator, Eq. 8 and the closed-form statistics run in one
    compiled pass (:func:`model._kernels.paper_stats`); the general path
    gives the same numbers (tested) through :class:`Stiffness`.
    """
    if dofs not in DOF_SETS:
        raise ValueError(f"dofs = {dofs!r}; allowed: {tuple(DOF_SETS)}")
    if not np.isfinite(eta) or eta < 0:
        raise ValueError(f"loss factor = {eta!r}; it must be finite and >= 0")
    x, flags = as_design_array(joint)
    mass = MassProperties.fem_mockup() if mass is None else mass
    conditions = Conditions() if conditions is None else conditions
    m6 = np.atleast_2d(mass.modal_masses()).reshape(-1, 6)
    vel = np.atleast_2d(conditions.velocity)
    disp = np.atleast_2d(conditions.displacement)
    force = np.atleast_2d(conditions.force)
    torque = np.atleast_2d(conditions.torque)
    cm = np.atleast_2d(mass.cm)
    sizes = [len(x), len(m6), len(vel), len(disp), len(force), len(torque), len(cm)]
    N = max(sizes)
    if any(s_ not in (1, N) for s_ in sizes):
        raise ValueError(f"inputs have incompatible batch sizes {sizes}; each must be 1 or {N}")
    Q6 = np.concatenate(np.broadcast_arrays(force, torque + np.cross(cm, force)), axis=1)
    if len(x) != N:
        x = np.repeat(x, N, axis=0)
        flags = np.repeat(flags, N)
    sel = np.array(DOF_SETS[dofs], dtype=np.int64)
    n = len(sel)
    ps = np.asarray(envelope, float)
    peak, tpk, first, tfirst, pdef, init, f, zeta = (np.empty((N, n)) for _ in range(8))
    env = np.empty((N, n, len(ps)))
    _kernels.paper_stats(
        np.ascontiguousarray(x),
        K0["x"],
        K0["z"],
        K0["theta"],
        _K_PSI_SCALE,
        np.ascontiguousarray(m6),
        eta,
        np.ascontiguousarray(disp),
        np.ascontiguousarray(vel),
        np.ascontiguousarray(Q6),
        sel,
        ps,
        peak,
        tpk,
        first,
        tfirst,
        env,
        pdef,
        init,
        f,
        zeta,
    )
    return _result(
        sel,
        "paper",
        ps,
        (peak, tpk, first, tfirst, env, pdef, init, f, zeta),
        np.broadcast_to(np.linalg.norm(vel[:, :3], axis=1), (N,)).copy(),
        flags,
    )


@dataclass(frozen=True)
class TimeHistory:
    """Time histories of N cases on a common time grid.

    Attributes
    ----------
    t : (T,) [s]
    deflection : (N, n, T) joint deflections per DoF [m, rad]
    velocity : (N, n, T)
    load : (N, n, T) joint loads per DoF [N, N m] (Eq. 4)
    dofs : tuple of str
    """

    t: np.ndarray
    dofs: tuple[str, ...]
    deflection: np.ndarray
    velocity: np.ndarray
    load: np.ndarray
    b_lc: float = B_LC

    def signal(self, name: str) -> np.ndarray:
        """A load (``F_z``, ``T_y``...), a deflection (``z``...) or a load-cell
        channel (``F_ch0``, ``F_ch1``), shape (N, T)."""
        names = [LOADS[DOFS.index(d)] for d in self.dofs]
        if name in names:
            return self.load[:, names.index(name)]
        if name in self.dofs:
            return self.deflection[:, self.dofs.index(name)]
        if name in ("F_ch0", "F_ch1"):
            Fz, Ty = self.signal("F_z"), self.signal("T_y")
            sign = 1.0 if name == "F_ch0" else -1.0
            # Eq. 20 inverted: F_z = F0 + F1, T_y = b/2 (F0 - F1)
            return 0.5 * Fz + sign * Ty / self.b_lc
        raise KeyError(f"unknown signal {name!r}; have {names + list(self.dofs)} and F_ch0/F_ch1")

    def plot(self, signals=("F_z", "T_y"), cases=None, labels=None):
        """A plotly figure of ``signals`` against time, one subplot each.

        Plotting is kept apart from computation: plotly is imported here only.
        """
        from plotly.subplots import make_subplots

        cases = range(self.load.shape[0]) if cases is None else cases
        fig = make_subplots(rows=len(signals), cols=1, shared_xaxes=True)
        for r, name in enumerate(signals, start=1):
            y = self.signal(name)
            for i in cases:
                label = labels[i] if labels else f"case {i}"
                fig.add_scatter(
                    x=self.t, y=y[i], mode="lines", name=f"{label}: {name}", row=r, col=1
                )
            fig.update_yaxes(title_text=f"{name} [{_UNITS.get(name, '')}]", row=r, col=1)
        fig.update_xaxes(title_text="time after latch [s]", row=len(signals), col=1)
        return fig

    def to_pandas(self, case: int = 0):
        """Long table of one case: t_s and every load, deflection and channel."""
        import pandas as pd

        d = {"t_s": self.t}
        names = [LOADS[DOFS.index(x)] for x in self.dofs]
        for j, nm in enumerate(names):
            d[nm] = self.load[case, j]
        for j, nm in enumerate(self.dofs):
            d[nm] = self.deflection[case, j]
        if "F_z" in names and "T_y" in names:
            d["F_ch0"] = self.signal("F_ch0")[case]
            d["F_ch1"] = self.signal("F_ch1")[case]
        return pd.DataFrame(d)


def _sdof_history(m, c, k, q0, v0, f, t):
    """Closed-form q(t), q'(t) of damped oscillators (N,) on t (T,), any damping."""
    sigma = (0.5 * c / m)[:, None]
    wn2 = (k / m)[:, None]
    Delta = wn2 - sigma**2
    Delta = np.where(np.abs(Delta) <= 1e-10 * wn2, 0.0, Delta)
    P = (q0 - f / k)[:, None]
    D = v0[:, None]
    beta = D + sigma * P
    T = t[None, :]
    w = np.sqrt(np.abs(Delta))
    # e^{-sigma t} C(t) and e^{-sigma t} S(t), written without cosh/sinh overflow
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        up, dn = np.exp((w - sigma) * T), np.exp(-(w + sigma) * T)
        ed = np.exp(-sigma * T)
        eC = np.where(Delta > 0, ed * np.cos(w * T), np.where(Delta < 0, 0.5 * (up + dn), ed))
        eS = np.where(
            Delta > 0,
            ed * np.sin(w * T) / w,
            np.where(Delta < 0, 0.5 * (up - dn) / w, T * ed),
        )
    q = (f / k)[:, None] + P * eC + beta * eS
    E = -sigma * beta - Delta * P
    qd = D * eC + E * eS
    return q, qd


def time_response(
    joint,
    mass: MassProperties | None = None,
    conditions: Conditions | None = None,
    t=None,
    *,
    fidelity: str = "paper",
    dofs: str = "planar",
    damping_coefficients=None,
    loss_factor: float | LossFactor = 0.15,
    b_lc: float = B_LC,
) -> TimeHistory:
    """Exact time histories on the grid ``t`` (default 0-2 s at 1 kHz).

    Same inputs as :func:`simulate`; evaluated from the closed-form /
    modal solution, not integrated.
    """
    sys = _assemble(joint, mass, conditions, fidelity, dofs, damping_coefficients, loss_factor)
    t = np.linspace(0.0, 2.0, 2001) if t is None else np.asarray(t, float)
    N, n = sys.k.shape
    q = np.empty((N, n, t.size))
    qd = np.empty((N, n, t.size))
    for idx in sys.blocks:
        if len(idx) == 1:
            j = idx[0]
            q[:, j], qd[:, j] = _sdof_history(
                sys.M[:, j, j],
                sys.c[:, j],
                sys.k[:, j],
                sys.q0[:, j],
                sys.v0[:, j],
                sys.Q[:, j],
                t,
            )
        else:
            lam, _, Rq, wgt, qss = _modes(sys, idx)
            E = np.exp(lam[:, :, None] * t[None, None, :]) * wgt[:, :, None]
            q[:, idx] = qss[:, :, None] + np.einsum("njk,nkt->njt", Rq, E).real
            qd[:, idx] = np.einsum("njk,nkt->njt", Rq * lam[:, None, :], E).real
    load = sys.k[:, :, None] * q + sys.c[:, :, None] * qd
    return TimeHistory(
        t=t,
        dofs=tuple(DOFS[i] for i in sys.sel),
        deflection=q,
        velocity=qd,
        load=load,
        b_lc=b_lc,
    )
