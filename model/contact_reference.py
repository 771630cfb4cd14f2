"""Reference solution of the soft-docking phase with ``scipy.integrate.solve_ivp``.

Independent of the compiled path (:mod:`model._contact_kernel` with
:mod:`model._contact_law`, :mod:`model._free_flight`, :mod:`model._tsit5`,
:mod:`model._contact_events` and :mod:`model._contact_peaks`, and the assembly in
:mod:`model.contact`): nothing of them is called. The
equations of motion are written out again here, in plain numpy, from the
physical description:

* chaser: a rigid body (mass m_c, inertia I_c about its CM) moving in the
  plane, state (X, Z, phi) of its CM and its angle about +y; the probe is a
  capsule of radius r_t on its axis, from the tip-sphere centre back along
  the shaft; a constant thrust T along the chaser axis acts at the CM;
* drogue: the joint's mobile part B, CM at the joint centre CJ, deflected by
  (x, z, theta) and held by the joint's springs and dampers per DoF, ``k q +
  c q'`` (Eq. 4), damping from Eq. 8 with the docked modal masses (Eq. 2 of
  chaser + drogue) unless given;
* geometry in the drogue frame: on each side the mouth rim corner
  (r_m, z_m), the cone wall down to the throat (r_r, z_b), the receptacle
  wall to the bottom corner (r_r, z_e), and the bottom plane z = z_e; the
  gap of a side is the distance between that polyline and the probe axis
  segment (a segment-segment distance, computed here by closest points)
  minus r_t, the gap of the bottom the tip sphere's clearance to the plane;
* normal force: Hunt-Crossley ``k_c d^n (1 + 3 (1 - e) / 2 * d' / v_in)``,
  clipped at zero, v_in the penetration rate at the located onset (floored);
  friction: regularised Coulomb ``-mu F_n tanh(v_t / v_eps)``, both at the
  drogue surface point, opposite on the two bodies.

Integrated one case at a time, contact by contact: LSODA at rtol 1e-10 (max
step 1 ms, so that no brief contact falls between two event checks) with
terminal events at every contact onset (a gap crossing zero downward),
separation (upward), latch, back-out and miss; at each event the contact set
is switched and the integration restarts. Peaks are read from the dense
output on a 10 us grid, then located on the dense output of the largest
sample's segment between its neighbours (bounded Brent, to 1e-12 s).

Slow by design (a Python right-hand side); used only by the tests and the
benchmark.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from .chi import Stiffness, stiffness
from .contact import TABLE3_JOINTS, Approach, Interface
from .damping import KCPreset, damping
from .design import JointDesign
from .mass import MassProperties

__all__ = ["reference_capture"]

_FAR = 1.0  # gap reported where a feature cannot touch (the bottom outside the receptacle)


# ---------------------------------------------------------------------------
# geometry


def _rot(a: float, bx: float, bz: float) -> tuple[float, float]:
    """Rotate a body vector by angle a about +y (x toward z positive for a > 0)."""
    c, s = math.cos(a), math.sin(a)
    return bx * c + bz * s, -bx * s + bz * c


def _rot_t(a: float, wx: float, wz: float) -> tuple[float, float]:
    """Inverse rotation (world -> body frame)."""
    c, s = math.cos(a), math.sin(a)
    return wx * c - wz * s, wx * s + wz * c


def _closest_on_segment(px, pz, ax, az, bx, bz):
    """Closest point to p on segment a-b."""
    dx, dz = bx - ax, bz - az
    L2 = dx * dx + dz * dz
    u = 0.0 if L2 == 0.0 else min(1.0, max(0.0, ((px - ax) * dx + (pz - az) * dz) / L2))
    return ax + u * dx, az + u * dz


def _segment_pair(p0, p1, q0, q1):
    """Closest points (on p0-p1, on q0-q1) of two non-crossing segments and their distance.

    The minimum of a non-crossing pair lies at an end point of one of them, so
    the four end point to segment distances are compared.
    """
    best = (math.inf, None, None)
    cands = []
    for ex, ez in (p0, p1):
        cx, cz = _closest_on_segment(ex, ez, q0[0], q0[1], q1[0], q1[1])
        cands.append((math.hypot(ex - cx, ez - cz), (ex, ez), (cx, cz)))
    for ex, ez in (q0, q1):
        cx, cz = _closest_on_segment(ex, ez, p0[0], p0[1], p1[0], p1[1])
        cands.append((math.hypot(ex - cx, ez - cz), (cx, cz), (ex, ez)))
    for c in cands:
        if c[0] < best[0]:
            best = c
    return best


class _Case:
    """One case: parameters in SI, the drogue geometry and the equations of motion."""

    def __init__(self, k3, c3, mc, ic, cmx, cmz, iface: Interface, thrust: float, tip_offset):
        self.kx, self.kz, self.kt = k3
        self.cx, self.cz, self.ct = c3
        self.mc, self.ic, self.cmx, self.cmz = mc, ic, cmx, cmz
        self.md, self.id = iface.drogue_mass, iface.drogue_inertia
        self.kc, self.n = iface.contact_stiffness, iface.contact_exponent
        self.e, self.mu, self.veps = iface.restitution, iface.friction, iface.friction_velocity
        self.vmin = iface.min_approach_velocity
        self.T = thrust
        self.rt, self.Ls = iface.tip_radius, iface.shaft_length
        rm, zm, rr = iface.mouth_radius, iface.mouth_z, iface.receptacle_radius
        zb = zm + (rm - rr) / math.tan(iface.half_angle)  # throat
        ze = zb + iface.receptacle_depth  # bottom
        self.rm, self.zm, self.rr, self.zb, self.ze = rm, zm, rr, zb, ze
        self.z_latch = ze - self.rt + iface.latch_penetration
        self.r_latch = iface.latch_radius
        self.z_back = zm - iface.backout_distance
        self.tip = tip_offset  # tip centre ahead of the reference point on the chaser axis

    # -- the probe in the drogue frame
    def probe(self, y):
        """Tip centre P and shaft end S, drogue frame."""
        X, Z, phi, x, z, th = y[:6]
        bx = -self.cmx
        out = []
        for bz in (self.tip - self.cmz, self.tip - self.cmz - self.Ls):
            wx, wz = _rot(phi, bx, bz)
            out.append(_rot_t(th, X + wx - x, Z + wz - z))
        return out[0], out[1]

    def features(self, y):
        """[(gap, n (on the probe, drogue frame), c (drogue surface point, drogue frame))] x 3."""
        P, S = self.probe(y)
        res = []
        for side in (1.0, -1.0):  # right wall polyline, then left (mirror image)
            A = (side * self.rm, self.zm)
            B = (side * self.rr, self.zb)
            C = (side * self.rr, self.ze)
            best = None
            for q0, q1 in ((A, B), (B, C)):
                d, pa, pc = _segment_pair(S, P, q0, q1)
                if best is None or d < best[0]:
                    best = (d, pa, pc)
            d, pa, pc = best
            n = ((pa[0] - pc[0]) / d, (pa[1] - pc[1]) / d) if d > 0 else (-side, 0.0)
            res.append((d - self.rt, n, pc))
        if abs(P[0]) < self.rr and self.ze - P[1] >= 0.0:
            res.append((self.ze - P[1] - self.rt, (0.0, -1.0), (P[0], self.ze)))
        else:
            res.append((_FAR, (0.0, -1.0), (P[0], self.ze)))
        return res

    def gaps(self, y):
        return [f[0] for f in self.features(y)]

    def latch(self, y):
        P, _ = self.probe(y)
        return min(P[1] - self.z_latch, self.r_latch - abs(P[0]))

    # -- contact kinematics and forces (world frame)
    def _contact(self, y, f):
        X, Z, phi, x, z, th, Xd, Zd, phid, xd, zd, thd = y
        g, n, c = f
        nwx, nwz = _rot(th, *n)
        cwx, cwz = _rot(th, *c)
        cwx, cwz = cwx + x, cwz + z
        rc = (cwx - X, cwz - Z)  # from the chaser CM
        rd = (cwx - x, cwz - z)  # from CJ
        vp = (Xd + phid * rc[1], Zd - phid * rc[0])  # chaser material point
        vd = (xd + thd * rd[1], zd - thd * rd[0])  # drogue material point
        vr = (vp[0] - vd[0], vp[1] - vd[1])
        rate = -(vr[0] * nwx + vr[1] * nwz)  # penetration rate
        return (nwx, nwz), rc, rd, vr, rate

    def rhs(self, y, active, vin, out=None):
        """dy/dt (12,); fills ``out`` with the normal force per feature when given."""
        X, Z, phi, x, z, th, Xd, Zd, phid, xd, zd, thd = y
        Fc = [self.T * math.sin(phi), self.T * math.cos(phi)]
        Mc = 0.0
        Fd = [0.0, 0.0]
        Md = 0.0
        for j, f in enumerate(self.features(y)):
            if out is not None:
                out[j] = 0.0
            if not active[j] or f[0] >= 0.0:
                continue
            (nwx, nwz), rc, rd, vr, rate = self._contact(y, f)
            d = -f[0]
            Fn = self.kc * d**self.n * (1.0 + 1.5 * (1.0 - self.e) * rate / vin[j])
            Fn = max(Fn, 0.0)
            if out is not None:
                out[j] = Fn
            tx, tz = nwz, -nwx
            vt = vr[0] * tx + vr[1] * tz
            Ft = -self.mu * Fn * math.tanh(vt / self.veps) if self.mu > 0 else 0.0
            fx, fz = Fn * nwx + Ft * tx, Fn * nwz + Ft * tz
            Fc[0] += fx
            Fc[1] += fz
            Mc += rc[1] * fx - rc[0] * fz
            Fd[0] -= fx
            Fd[1] -= fz
            Md -= rd[1] * fx - rd[0] * fz
        return np.array(
            [
                Xd,
                Zd,
                phid,
                xd,
                zd,
                thd,
                Fc[0] / self.mc,
                Fc[1] / self.mc,
                Mc / self.ic,
                (Fd[0] - self.kx * x - self.cx * xd) / self.md,
                (Fd[1] - self.kz * z - self.cz * zd) / self.md,
                (Md - self.kt * th - self.ct * thd) / self.id,
            ]
        )

    def penetration_rate(self, y, j):
        return self._contact(y, self.features(y)[j])[4]

    # -- start pose
    def start(self, lateral, tilt, vx, vz, w, gap0):
        """State 0.1 mm (``gap0``) before first touch, the tip at ``lateral``, axis at ``tilt``."""
        bx, bz = -self.cmx, self.tip - self.cmz
        rx, rz = _rot(tilt, bx, bz)  # CM -> tip, world

        def y_at(tip_z, tip_x=lateral):
            y = np.zeros(12)
            y[0], y[1], y[2] = tip_x - rx, tip_z - rz, tilt
            return y

        def gmin(tip_z):
            return min(self.gaps(y_at(tip_z)))

        z0 = self.zm - self.rt - self.Ls * abs(math.sin(tilt)) - 0.002
        zs = np.arange(z0, self.ze + 1e-4, 1e-4)
        sp = math.hypot(vx, vz)
        ux, uz = (vx / sp, vz / sp) if sp > 0 else (0.0, 1.0)
        prev = zs[0]
        for zc in zs:
            if gmin(zc) <= 0.0:
                ztouch = brentq(gmin, prev, zc, xtol=1e-15, rtol=4 * np.finfo(float).eps)
                y = y_at(ztouch - gap0 * uz, lateral - gap0 * ux)
                break
            prev = zc
        else:  # never touches moving along the axis
            y = y_at(self.zm - self.rt - gap0)
        y[6], y[7], y[8] = vx - w * rz, vz + w * rx, w
        return y


# ---------------------------------------------------------------------------
# the joint and the chaser


def _bottom_z(iface: Interface) -> float:
    """z of the receptacle bottom in the drogue frame: mouth plane, cone, receptacle depth."""
    cone = (iface.mouth_radius - iface.receptacle_radius) / math.tan(iface.half_angle)
    return iface.mouth_z + cone + iface.receptacle_depth


def _joint(joint, mass: MassProperties, iface: Interface, loss_factor, damping_coefficients, tipz):
    """(k, c) (N, 6) written from the inputs: k printed, from Table 3 or the chi-estimator;
    c printed or Eq. 8 with the docked modal masses (chaser + drogue about CJ)."""
    # the chaser's CM about CJ when docked: shift by the reference point's position
    ref_z = _bottom_z(iface) - iface.tip_radius - tipz
    m_docked = MassProperties(
        mass.mass, mass.inertia_cm, np.asarray(mass.cm, float) + [0.0, 0.0, ref_z]
    )
    m6 = (
        np.atleast_2d(m_docked.modal_masses()).reshape(-1, 6)
        + np.r_[[iface.drogue_mass] * 3, [iface.drogue_inertia] * 3]
    )
    if isinstance(joint, KCPreset):
        k6, c6 = np.atleast_2d(joint.k6()), np.atleast_2d(joint.c6())
    else:
        if isinstance(joint, str):
            k6 = np.atleast_2d(TABLE3_JOINTS[joint])
        elif isinstance(joint, Stiffness):
            k6 = np.atleast_2d(joint.as_array())
        elif isinstance(joint, (JointDesign, list, tuple, np.ndarray)):
            k6 = np.atleast_2d(stiffness(joint).as_array())
        else:
            raise TypeError(f"unsupported joint {type(joint).__name__}")
        c6 = np.atleast_2d(damping(k6, m6, loss_factor))
    if damping_coefficients is not None:
        c6 = np.atleast_2d(np.asarray(damping_coefficients, float))
    return k6, c6


def _tracked(case: _Case, y, active, vin, fn) -> np.ndarray:
    """|F_z|, |T_y| of the joint, the largest normal force and the largest
    penetration of an active contact at state y."""
    case.rhs(y, active, vin, fn)
    g = np.array(case.gaps(y))
    pa = -g[active]
    return np.array(
        [
            abs(case.kz * y[4] + case.cz * y[10]),
            abs(case.kt * y[5] + case.ct * y[11]),
            fn.max(),
            pa.max() if pa.size else 0.0,
        ]
    )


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
    """Per-case solve_ivp integration of the contact phase of :func:`model.capture`.

    Returns a dict of (N,) arrays: ``outcome`` (str), ``captured``,
    ``n_contacts``, ``peak_contact_force``, ``latch_time`` (from first
    contact, NaN if not captured), ``contact_velocity``, ``peak_F_z``,
    ``peak_T_y``, ``first_F_z``, ``first_T_y``, ``max_penetration``,
    ``y_end`` (N, 12).
    """
    iface = Interface.bench() if interface is None else interface
    mass = MassProperties.bench_mockup() if mass is None else mass
    tipz = (
        iface.probe_offset
        if iface.probe_offset is not None
        else _bottom_z(iface) - iface.tip_radius
    )
    k6, c6 = _joint(joint, mass, iface, loss_factor, damping_coefficients, tipz)
    mc = np.atleast_1d(mass.mass).reshape(-1)
    Ic = np.asarray(mass.inertia_cm, float).reshape(-1, 3, 3)[:, 1, 1]
    cm = np.asarray(mass.cm, float).reshape(-1, 3)
    N = max(len(k6), len(c6), len(mc), len(cm), len(approach))
    ap = {
        f: np.broadcast_to(np.asarray(getattr(approach, f), float), (N,))
        for f in ("lateral", "tilt", "lateral_velocity", "axial_velocity", "tilt_rate")
    }
    pick = lambda a, i: a[i if len(a) > 1 else 0]  # noqa: E731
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
    res["y_end"] = np.empty((N, 12))
    atol = np.array([1e-13, 1e-13, 1e-12, 1e-13, 1e-13, 1e-12] + [1e-12] * 6)
    for i in range(N):
        k, c = pick(k6, i), pick(c6, i)
        case = _Case(
            (k[0], k[2], k[4]),
            (c[0], c[2], c[4]),
            float(pick(mc, i)),
            float(pick(Ic, i)),
            float(pick(cm, i)[0]),
            float(pick(cm, i)[2]),
            iface,
            float(thrust),
            tipz,
        )
        y0 = case.start(
            ap["lateral"][i],
            ap["tilt"][i],
            ap["lateral_velocity"][i],
            ap["axial_velocity"][i],
            ap["tilt_rate"][i],
            iface.start_gap,
        )
        out = _one(case, y0, t_max, episode_gap, rtol, atol, method, sample_dt, max_step)
        for kk in keys:
            res[kk][i] = out[kk]
        res["outcome"][i] = out["outcome"]
        res["y_end"][i] = out["y_end"]
    res["captured"] = res["captured"].astype(bool)
    res["n_contacts"] = res["n_contacts"].astype(int)
    return res


def _one(case: _Case, y0, t_max, episode_gap, rtol, atol, method, sample_dt, max_step):
    nf = 3
    active = np.zeros(nf, bool)
    vin = np.ones(nf)
    fn = np.zeros(nf)

    def f(_t, y):
        return case.rhs(y, active, vin)

    def gap_event(j):
        def ev(_t, y):
            return case.gaps(y)[j]

        ev.terminal = True
        ev.direction = 1.0 if active[j] else -1.0
        return ev

    def latch_ev(_t, y):
        return case.latch(y)

    latch_ev.terminal, latch_ev.direction = True, 1.0

    def back_ev(_t, y):
        return case.probe(y)[0][1] - case.z_back

    back_ev.terminal, back_ev.direction = True, -1.0

    def miss_ev(_t, y):
        px, pz = case.probe(y)[0]
        return min(pz - case.zm, abs(px) - (case.rm + case.rt))

    miss_ev.terminal, miss_ev.direction = True, 1.0

    t, y = 0.0, y0.copy()
    outcome = "timeout"
    t_first, t_last_sep, t_second = np.nan, -np.inf, np.inf
    n_act = ncont = 0
    vi = np.nan
    ts_all, v_all, sg_all, segs = [], [], [], []
    while t < t_max:
        evs = [gap_event(j) for j in range(nf)] + [latch_ev, back_ev]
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
            for m in range(len(ts)):
                V[m] = _tracked(case, Y[:, m], active, vin, fn)
            segs.append((t, t1, sol.sol, active.copy(), vin.copy()))
            ts_all.append(ts)
            v_all.append(V)
            sg_all.append(np.full(len(ts), len(segs) - 1))
        fired = [k for k, te in enumerate(sol.t_events) if len(te)]
        if sol.status == 0 or not fired:
            t, y = t1, sol.y[:, -1]
            break
        k = min(fired, key=lambda k: sol.t_events[k][0])
        t = sol.t_events[k][0]
        y = sol.y_events[k][0].copy()
        if k < nf:
            if active[k]:
                active[k] = False
                n_act -= 1
                if n_act == 0:
                    t_last_sep = t
            else:
                vin[k] = max(case.penetration_rate(y, k), case.vmin)
                active[k] = True
                if n_act == 0:
                    if np.isnan(t_first):
                        t_first = t
                        # closing speed of the tip along the drogue axis
                        rx, _ = _rot(y[2], -case.cmx, case.tip - case.cmz)
                        vi = y[7] - y[8] * rx
                        ncont += 1
                    elif t - t_last_sep >= episode_gap:
                        ncont += 1
                        if ncont == 2:
                            t_second = t
                n_act += 1
        elif k == nf:
            outcome = "captured"
            break
        elif k == nf + 1:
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
        sg = np.concatenate(sg_all)
        order = np.argsort(ts, kind="stable")
        ts, V, sg = ts[order], V[order], sg[order]

        def refine(q, i, t_hi=np.inf):
            # the largest sample, then the maximum on the dense output of its
            # segment between its neighbours (bounded Brent)
            t0, t1, dense, act, vi = segs[sg[i]]
            a = max(ts[i - 1] if i > 0 else ts[i], t0)
            b = min(ts[i + 1] if i + 1 < len(ts) else ts[i], t1, t_hi)
            best = V[i, q]
            if b > a:
                g = lambda tt: -_tracked(case, dense(tt), act, vi, fn)[q]  # noqa: E731
                r = minimize_scalar(g, bounds=(a, b), method="bounded", options={"xatol": 1e-12})
                best = max(best, -r.fun)
            return best

        for q in range(4):
            v = V[:, q]
            i = int(np.argmax(v))
            peaks[q] = refine(q, i)
            w = ts <= t_second
            i1 = int(np.argmax(np.where(w, v, -np.inf)))
            firsts[q] = refine(q, i1, t_second)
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
        "max_penetration": peaks[3],
        "y_end": y,
    }
