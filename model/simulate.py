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

Both are solved exactly: uncoupled DoFs in closed form (:mod:`model._sdof`),
coupled blocks of 2-3 DoFs by their characteristic polynomial and residues
(:mod:`model._block`), larger ones by eigen-decomposition of their state
matrix (complex modes, so non-proportional damping is exact), peaks located
at the roots of the signal's derivative (:mod:`model._modal`).
No time stepping is involved; :mod:`model.reference` integrates the same
equations with ``scipy.integrate.solve_ivp`` for the tests.

Sign conventions: q is the deflection of B relative to A at CJ in the joint
frame; the load on the stator is the joint's reaction ``k q + c q'`` per DoF
(Eq. 4), F_x, F_y, F_z, T_x, T_y, T_z for x, y, z, phi, theta, psi.
"""

from __future__ import annotations

import numpy as np

from . import _block, _modal, _sdof
from . import _layout as L
from .assembly import _assemble, _block_frequencies, _modes, single_case
from .chi import _ANCHOR, _K_PSI_SCALE, DOFS, K0, Stiffness
from .conditions import DOF_SETS, Conditions
from .damping import KCPreset, LossFactor
from .design import as_design_array
from .mass import MassProperties
from .results import B_LC, TimeHistory, TransientResult

__all__ = ["simulate", "simulate_chunks", "time_response"]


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
    extrapolate: bool = False,
    anchor: bool = False,
    squeeze: bool | None = None,
) -> TransientResult:
    """Exact transient after latch for one or N cases, vectorised.

    Parameters
    ----------
    joint : Stiffness, JointDesign, list of JointDesign, (6,) or (N, 6) design array, or KCPreset
        The joint: its stiffness (from :func:`model.stiffness` or measured),
        designs to estimate it from (Eq. 13-16), or a printed (k, c) preset
        (whose damping is then used as printed).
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
    extrapolate, anchor : bool
        As for :func:`model.stiffness` (used when ``joint`` holds designs).
    squeeze : bool, optional
        Drop the case axis of the result's accessors; default: when every
        input is a single case (one design, mass properties, conditions).

    Returns
    -------
    TransientResult
    """
    sq = single_case(joint, mass, conditions) if squeeze is None else bool(squeeze)
    if (
        fidelity == "paper"
        and damping_coefficients is None
        and not isinstance(joint, (Stiffness, KCPreset))
        and not (isinstance(loss_factor, LossFactor) and loss_factor.frequency_dependent)
    ):
        eta = loss_factor.eta if isinstance(loss_factor, LossFactor) else loss_factor
        return _simulate_paper_designs(
            joint, mass, conditions, dofs, float(eta), envelope, extrapolate, anchor, sq
        )
    sys = _assemble(
        joint,
        mass,
        conditions,
        fidelity,
        dofs,
        damping_coefficients,
        loss_factor,
        extrapolate,
        anchor,
    )
    ps = np.asarray(envelope, float)
    N, n = sys.k.shape
    out = L.allocate(N, n, len(ps))
    single = np.array([idx[0] for idx in sys.blocks if len(idx) == 1], dtype=np.int64)
    if single.size:
        _sdof.sdof_stats(
            sys.Mdiag,
            sys.c_rows,
            sys.k_rows,
            sys.q0_rows,
            sys.v0_rows,
            sys.Q_rows,
            single,
            ps,
            out,
        )
    for idx in sys.blocks:
        if len(idx) in (2, 3):
            _block.block_stats(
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
                out,
            )
        elif len(idx) > 3:  # larger blocks (6-DoF with an off-axis CM): numpy eigen-path
            lam, Rf, Rq, wgt, qss = _modes(sys, idx)
            for jj, j in enumerate(idx):
                o = _modal.modal_stats(
                    lam,
                    np.ascontiguousarray(Rf[:, jj, :]),
                    wgt,
                    sys.Q[:, j].copy(),
                    ps,
                    float(horizon),
                    int(points_per_period),
                )
                out[:, j, L.PEAK : L.T_FIRST + 1] = o[:, :4]
                out[:, j, L.INITIAL] = o[:, 4]
                out[:, j, L.ENVELOPE :] = o[:, 5:]
                od = _modal.modal_stats(
                    lam,
                    np.ascontiguousarray(Rq[:, jj, :]),
                    wgt,
                    qss[:, jj].copy(),
                    ps[:0],
                    float(horizon),
                    int(points_per_period),
                )
                out[:, j, L.DEFLECTION] = od[:, 0]
            f, z = _block_frequencies(sys, idx, lam)
            out[:, idx, L.FREQUENCY], out[:, idx, L.DAMPING] = f, z
    _sdof.sort_rows(out)
    return TransientResult(
        dofs=tuple(DOFS[i] for i in sys.sel),
        fidelity=fidelity,
        envelope_fractions=tuple(float(p) for p in ps),
        data=out,
        speeds=np.ascontiguousarray(sys.v_i, float),
        flags=np.asarray(sys.extrapolated, bool),
        squeeze=sq,
    )


def simulate_chunks(
    designs,
    chunk_size: int = 1 << 17,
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
    extrapolate: bool = False,
    anchor: bool = False,
):
    """Evaluate a large design array in chunks, bounding memory.

    Yields ``(start, TransientResult)`` for consecutive slices of ``designs``
    ((N, 6) array, SI) of at most ``chunk_size`` rows; the other arguments are
    those of :func:`simulate` (mass properties and conditions must then be
    shared by every design, i.e. carry a single row). The caller reduces each
    chunk's result (keeps the columns it needs) before asking for the next.
    """
    x = np.atleast_2d(np.asarray(designs, float))
    for start in range(0, len(x), chunk_size):
        yield (
            start,
            simulate(
                x[start : start + chunk_size],
                mass,
                conditions,
                fidelity=fidelity,
                dofs=dofs,
                damping_coefficients=damping_coefficients,
                loss_factor=loss_factor,
                envelope=envelope,
                horizon=horizon,
                points_per_period=points_per_period,
                extrapolate=extrapolate,
                anchor=anchor,
                squeeze=False,
            ),
        )


def _simulate_paper_designs(
    joint, mass, conditions, dofs, eta, envelope, extrapolate, anchor, squeeze
) -> TransientResult:
    """Fast path of :func:`simulate` for the paper fidelity given designs.

    The chi-estimator, Eq. 8 and the closed-form statistics run in one
    compiled pass (:func:`model._sdof.paper_stats`); the general path gives
    the same numbers (tested) through :class:`Stiffness`.
    """
    if dofs not in DOF_SETS:
        raise ValueError(f"dofs = {dofs!r}; allowed: {tuple(DOF_SETS)}")
    if not np.isfinite(eta) or eta < 0:
        raise ValueError(f"loss factor = {eta!r}; it must be finite and >= 0")
    x, flags = as_design_array(joint, extrapolate=extrapolate)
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
    ps = np.asarray(envelope, float)
    out = L.allocate(N, len(sel), len(ps))
    a = _ANCHOR if anchor else np.ones(6)  # anchoring divides each k by its nominal product
    _sdof.paper_stats(
        np.ascontiguousarray(x),
        K0["x"] / a[0],
        K0["z"] / a[2],
        K0["theta"] / a[3],
        _K_PSI_SCALE,
        np.ascontiguousarray(m6),
        eta,
        np.ascontiguousarray(disp),
        np.ascontiguousarray(vel),
        np.ascontiguousarray(Q6),
        sel,
        ps,
        out,
    )
    return TransientResult(
        dofs=tuple(DOFS[i] for i in sel),
        fidelity="paper",
        envelope_fractions=tuple(float(p) for p in ps),
        data=out,
        speeds=np.broadcast_to(np.linalg.norm(vel[:, :3], axis=1), (N,)).copy(),
        flags=np.asarray(flags, bool),
        squeeze=squeeze,
    )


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
    extrapolate: bool = False,
    anchor: bool = False,
    squeeze: bool | None = None,
) -> TimeHistory:
    """Exact time histories on the grid ``t`` (default 0-2 s at 1 kHz).

    Same inputs as :func:`simulate` (``b_lc`` is the load-cell spacing of
    Eq. 20 for the channel signals); evaluated from the closed-form / modal
    solution, not integrated.
    """
    sq = single_case(joint, mass, conditions) if squeeze is None else bool(squeeze)
    sys = _assemble(
        joint,
        mass,
        conditions,
        fidelity,
        dofs,
        damping_coefficients,
        loss_factor,
        extrapolate,
        anchor,
    )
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
        t=t, dofs=tuple(DOFS[i] for i in sys.sel), q=q, qd=qd, loads=load, b_lc=b_lc, squeeze=sq
    )
