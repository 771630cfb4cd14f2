"""Reference solution of the soft-docking phase with ``scipy.integrate.solve_ivp``.

The same equations of motion as :mod:`model._contact_kernel` (its ``rhs``,
``gaps`` and ``latch_function`` are called, so the reference checks the
integrator, the event handling and the bookkeeping, not the contact law),
integrated one case at a time, contact by contact: LSODA at rtol 1e-10 (max
step 1 ms, so that no brief contact falls between two event checks) with
terminal events at every contact onset (a gap crossing zero downward),
separation (upward), latch, back-out and miss; at each event the contact set
is switched (v_in taken at the located onset) and the integration restarts.
Peaks are read from the dense output on a 10 us grid and refined by a
parabola through the largest sample and its neighbours.

Slow by design (a Python right-hand side); used only by the tests and the
benchmark.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from . import _contact_kernel as K
from .contact import OUTCOMES, Approach, Interface, _assemble

__all__ = ["reference_capture"]


def _parabola(t, v, i):
    if 0 < i < len(v) - 1:
        return K._parabola_max(t[i - 1], v[i - 1], t[i], v[i], t[i + 1], v[i + 1])
    return v[i]


def reference_capture(
    joint,
    mass,
    approach: Approach,
    interface: Interface | None = None,
    *,
    thrust: float = 0.076,
    t_max: float = 5.0,
    episode_gap: float = 2e-3,
    loss_factor=0.15,
    damping_coefficients=None,
    rtol: float = 1e-10,
    method: str = "LSODA",
    sample_dt: float = 1e-5,
    max_step: float = 1e-3,
) -> dict[str, np.ndarray]:
    """Per-case solve_ivp integration of :func:`model.capture`'s contact phase.

    Returns a dict of (N,) arrays: ``outcome`` (str), ``captured``,
    ``n_contacts``, ``peak_contact_force``, ``latch_time`` (from first
    contact, NaN if not captured), ``contact_velocity``, ``peak_F_z``,
    ``peak_T_y``, ``first_F_z``, ``first_T_y``, ``max_penetration``,
    ``y_end`` (N, 12).
    """
    asm = _assemble(
        joint,
        mass,
        approach,
        interface,
        thrust=thrust,
        t_max=t_max,
        loss_factor=loss_factor,
        damping_coefficients=damping_coefficients,
    )
    N = asm.n
    keys = (
        "captured",
        "n_contacts",
        "peak_contact_force",
        "latch_time",
        "contact_velocity",
        "peak_F_z",
        "peak_T_y",
        "first_F_z",
        "first_T_y",
        "max_penetration",
    )
    res = {k: np.full(N, np.nan) for k in keys}
    res["outcome"] = np.empty(N, object)
    res["y_end"] = np.empty((N, K.NS))
    atol = np.array([1e-13, 1e-13, 1e-12, 1e-13, 1e-13, 1e-12] + [1e-12] * 6)
    for c in range(N):
        out = _one(
            asm.params[c], asm.y0[c], t_max, episode_gap, rtol, atol, method, sample_dt, max_step
        )
        for k in keys:
            res[k][c] = out[k]
        res["outcome"][c] = out["outcome"]
        res["y_end"][c] = out["y_end"]
    res["captured"] = res["captured"].astype(bool)
    res["n_contacts"] = res["n_contacts"].astype(int)
    return res


def _one(p, y0, t_max, episode_gap, rtol, atol, method, sample_dt, max_step):
    active = np.zeros(K.NF, np.bool_)
    vin = np.ones(K.NF)
    dy = np.empty(K.NS)
    fn = np.empty(K.NF)
    pen = np.empty(K.NF + 1)
    pd = np.empty(K.NF)
    g = np.empty(K.NF)

    def f(_t, y):
        K.rhs(y, p, active, vin, dy, fn, pen, pd)
        return dy.copy()

    def gap_event(j):
        def ev(_t, y):
            K.gaps(y, p, g)
            return g[j]

        ev.terminal = True
        ev.direction = 1.0 if active[j] else -1.0
        return ev

    def latch_ev(_t, y):
        return K.latch_function(y, p)

    latch_ev.terminal, latch_ev.direction = True, 1.0

    def back_ev(_t, y):
        return K.gaps(y, p, g)[1] - p[K.P_ZBACK]

    back_ev.terminal, back_ev.direction = True, -1.0

    def miss_ev(_t, y):
        px, pz = K.gaps(y, p, g)
        return min(pz - p[K.P_ZM], abs(px) - (p[K.P_RM] + p[K.P_RT]))

    miss_ev.terminal, miss_ev.direction = True, 1.0

    t, y = 0.0, y0.copy()
    outcome = "timeout"
    t_first, t_last_sep, t_second = np.nan, -np.inf, np.inf
    n_act = ncont = 0
    vi = np.nan
    ts_all, v_all = [], []
    pmax = 0.0
    while t < t_max:
        evs = [gap_event(j) for j in range(K.NF)] + [latch_ev, back_ev]
        if n_act == 0:
            evs.append(miss_ev)
        sol = solve_ivp(
            f,
            (t, t_max),
            y,
            method=method,
            rtol=rtol,
            atol=atol,
            events=evs,
            dense_output=True,
            max_step=max_step,
        )
        if sol.status < 0:  # pragma: no cover
            raise RuntimeError(sol.message)
        t1 = sol.t[-1]
        if not np.isnan(t_first):
            n_s = max(int(np.ceil((t1 - t) / sample_dt)), 2)
            ts = np.unique(np.concatenate([np.linspace(t, t1, n_s + 1), sol.t]))
            Y = sol.sol(ts)
            V = np.empty((len(ts), 4))
            for i in range(len(ts)):
                yi = Y[:, i]
                K.rhs(yi, p, active, vin, dy, fn, pen, pd)
                V[i, 0] = abs(p[K.P_KZ] * yi[4] + p[K.P_DZ] * yi[10])
                V[i, 1] = abs(p[K.P_KT] * yi[5] + p[K.P_DT] * yi[11])
                V[i, 2] = fn.max()
                pa = -pen[: K.NF][active]
                V[i, 3] = pa.max() if pa.size else 0.0
            ts_all.append(ts)
            v_all.append(V)
        fired = [k for k, te in enumerate(sol.t_events) if len(te)]
        if sol.status == 0 or not fired:
            t, y = t1, sol.y[:, -1]
            break
        k = min(fired, key=lambda k: sol.t_events[k][0])
        t = sol.t_events[k][0]
        y = sol.y_events[k][0].copy()
        if k < K.NF:
            if active[k]:
                active[k] = False
                n_act -= 1
                if n_act == 0:
                    t_last_sep = t
            else:
                K.rhs(y, p, active, vin, dy, fn, pen, pd)
                vin[k] = max(pd[k], p[K.P_VINMIN])
                active[k] = True
                if n_act == 0:
                    if np.isnan(t_first):
                        t_first = t
                        cph, sph = np.cos(y[2]), np.sin(y[2])
                        rx = -p[K.P_CX] * cph + (p[K.P_TIPZ] - p[K.P_CZ]) * sph
                        vi = y[7] - y[8] * rx
                        ncont += 1
                    elif t - t_last_sep >= episode_gap:
                        ncont += 1
                        if ncont == 2:
                            t_second = t
                n_act += 1
        elif k == K.NF:
            outcome = "captured"
            break
        elif k == K.NF + 1:
            outcome = "backed out"
            break
        else:
            outcome = "missed"
            break
    peaks = np.zeros(4)
    firsts = np.zeros(4)
    if ts_all:
        ts = np.concatenate(ts_all)
        V = np.concatenate(v_all)
        order = np.argsort(ts, kind="stable")
        ts, V = ts[order], V[order]
        for q in range(4):
            v = V[:, q]
            i = int(np.argmax(v))
            peaks[q] = _parabola(ts, v, i)
            w = ts <= t_second
            i1 = int(np.argmax(np.where(w, v, -np.inf)))
            firsts[q] = _parabola(ts, v, i1) if w[min(i1 + 1, len(w) - 1)] else v[i1]
        pmax = peaks[3]
    assert outcome in OUTCOMES
    return {
        "outcome": outcome,
        "captured": outcome == "captured",
        "n_contacts": ncont,
        "peak_contact_force": peaks[2],
        "latch_time": t - t_first if outcome == "captured" else np.nan,
        "contact_velocity": vi,
        "peak_F_z": peaks[0],
        "peak_T_y": peaks[1],
        "first_F_z": firsts[0],
        "first_T_y": firsts[1],
        "max_penetration": pmax,
        "y_end": y,
    }
