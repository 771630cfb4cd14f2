"""Assembly of the batched linear system ``M q'' + C q' + K q = Q`` of the docked chaser.

Shared by :func:`model.simulate` and :func:`model.time_response`: stiffness
(chi-estimator, a :class:`~model.Stiffness` or a printed preset), damping
(Eq. 8 or given), the mass matrix about CJ (Eq. 2 diagonal for the paper
fidelity, the full rigid-body matrix otherwise) and the constant generalised
load, restricted to a DoF set and split into coupled blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import connected_components

from .chi import DOFS, Stiffness, stiffness
from .conditions import DOF_SETS, FIDELITIES, Conditions
from .damping import KCPreset, damping
from .design import is_single
from .mass import MassProperties

__all__ = ["single_case"]


def single_case(joint, mass, conditions) -> bool:
    """True when every input is one case (python-control's squeeze rule)."""
    if isinstance(joint, Stiffness):
        j = joint.squeeze
    elif isinstance(joint, KCPreset):
        j = True
    else:
        j = is_single(joint)
    m = mass is None or mass.single
    c = conditions is None or conditions.single
    return bool(j and m and c)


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


def _assemble(
    k_in, mass, conditions, fidelity, dofs, c_in, loss_factor, extrapolate=False, anchor=False
) -> _System:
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
            k_in = stiffness(k_in, extrapolate=extrapolate, anchor=anchor)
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
