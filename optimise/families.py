"""The expensive parts of a problem's evaluation, each an object of its own.

Two parts of the objective and constraints cost contact-phase runs per design:

- :class:`ContactLoads`: the contact phase's initial peak loads (Table 3's F^_zi,
  T^_yi, Eq. 21) over the approach budget's corners, the objective's contact part;
- :class:`CaptureTolerance`: the computed misalignment tolerance
  (:func:`model.misalignment_tolerance`), the ``lateral`` and ``angular`` constraints.

Each is a function of the design alone: :class:`ContactLoads` is memoised exactly
per design; :class:`CaptureTolerance` per cell of 1e-3 of each parameter's range and
computed at the cell's centre, so the value a design gets does not depend on which
design of its cell came first. Each counts what it computed and how long it took
(:class:`FamilyStats`, the family's own record). The search engine's screen
(:class:`optimise.search.Screen`) decides which designs a part is computed for; the
problem's evaluation records, per design, whether each part was computed or
skipped and why (:data:`STATUS`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import model

__all__ = [
    "COMPUTED",
    "SKIPPED_BOUND",
    "SKIPPED_INFEASIBLE",
    "INVALID",
    "NOT_EVALUATED",
    "STATUS",
    "CONTACT_CASES",
    "FamilyStats",
    "ContactLoads",
    "CaptureTolerance",
    "SurrogatePart",
    "status_counts",
]

#: Status of an expensive part for one design (``Evaluation.status[family]``).
COMPUTED = 0
#: Skipped by the screen: the design (or its lower bound) cannot beat the incumbent.
SKIPPED_BOUND = 1
#: Skipped by the screen: another constraint is already violated.
SKIPPED_INFEASIBLE = 2
#: The design cannot be evaluated (d_i >= d_e).
INVALID = 3
#: Not part of this evaluation (e.g. the capture tolerance under per-sample overrides).
NOT_EVALUATED = 4
STATUS = (
    "computed",
    "skipped: cannot beat the incumbent",
    "skipped: another constraint is violated",
    "invalid design",
    "not evaluated",
)

#: Approach cases of the contact part of the objective, as fractions of the approach
#: budget (lateral, tilt): the budget rectangle's corners with the tip offset and the
#: tilt on the same and on opposite sides. Mirror symmetry (zero nominal lateral
#: velocity and tilt rate) gives the other two corners the same loads.
CONTACT_CASES = ((1.0, 1.0), (1.0, -1.0))


@dataclass
class FamilyStats:
    """What one expensive part computed: distinct designs (or cells), contact cases
    (where the part counts them) and seconds."""

    evaluations: int = 0
    seconds: float = 0.0
    cases: int = 0

    def to_dict(self) -> dict:
        return {"designs": self.evaluations, "cases": self.cases, "seconds": self.seconds}


def status_counts(status: np.ndarray) -> dict[str, int]:
    """How many designs have each status (names of :data:`STATUS`, zero counts left out)."""
    c = np.bincount(np.asarray(status, np.int64).ravel(), minlength=len(STATUS))
    return {STATUS[i]: int(n) for i, n in enumerate(c) if n}


def _todo(keys: list[bytes], cache: dict) -> list[int]:
    """Indices of the first design of each key not in ``cache``."""
    todo, seen = [], set()
    for i, key in enumerate(keys):
        if key not in cache and key not in seen:
            todo.append(i)
            seen.add(key)
    return todo


class ContactLoads:
    """Contact-phase Eq. 21 loads of designs: (N, 2) F^_z [N s/m], T^_y [N m s/m].

    The mean over :data:`CONTACT_CASES` (the approach budget's boundary, at the
    nominal closing speed) of the normalised initial peak (Table 3's F^_zi, T^_yi:
    first contact to the second contact episode, where each case stops); the
    joint's own k (chi-estimator) and Eq. 8 damping with the study's eta, the
    study's chaser, interface and thrust. All designs and cases of a call run in
    one vectorised :func:`model.capture` call; memoised per design and case (exact),
    so a screen may ask for one case first (:meth:`cases`: the others are >= 0, so one
    case bounds the mean from below).
    """

    def __init__(
        self,
        mass: model.MassProperties,
        interface: model.Interface,
        approach: dict,
        budget: tuple[float, float],
        *,
        thrust: float,
        loss_factor: float,
        rtol: float,
        t_max: float,
    ):
        self.mass, self.interface, self.approach = mass, interface, dict(approach)
        self.budget = (float(budget[0]), float(budget[1]))
        self.thrust, self.loss_factor = float(thrust), float(loss_factor)
        self.rtol, self.t_max = float(rtol), float(t_max)
        self._memo: dict[bytes, np.ndarray] = {}
        self.stats = FamilyStats()

    def cases(self, x, which=None, extrapolate: bool = True) -> np.ndarray:
        """The loads of each approach case (N, len(which), 2), memoised per design and case.

        ``which``: indices into :data:`CONTACT_CASES` (default all). Every missing
        (design, case) pair of the call runs in one vectorised :func:`model.capture`
        call; each case is integrated on its own, so its value does not depend on the
        batch it is computed in.
        """
        x = np.atleast_2d(np.asarray(x, float))
        which = list(range(len(CONTACT_CASES))) if which is None else list(which)
        keys = [xi.tobytes() for xi in x]
        todo, seen = [], set()
        for i, key in enumerate(keys):
            for j in which:
                if (key, j) not in self._memo and (key, j) not in seen:
                    todo.append((i, j))
                    seen.add((key, j))
        if todo:
            t0 = time.perf_counter()
            C = np.asarray(CONTACT_CASES)[[j for _, j in todo]]
            n = len(todo)
            k = model.stiffness(x[[i for i, _ in todo]], extrapolate=extrapolate).as_array()
            a = self.approach
            res = model.capture(
                model.Stiffness.from_array(k),
                self.mass,
                model.Approach(
                    C[:, 0] * self.budget[0],
                    C[:, 1] * self.budget[1],
                    np.full(n, a["lateral_velocity"]),
                    np.full(n, a["axial_velocity"]),
                    np.full(n, a["tilt_rate"]),
                ),
                self.interface,
                thrust=self.thrust,
                loss_factor=self.loss_factor,
                rtol=self.rtol,
                t_max=self.t_max,
                post_latch=False,
                stop_at_second_contact=True,
                squeeze=False,
            )
            v = np.stack([res.normalised_first_peak(L) for L in ("F_z", "T_y")], 1)
            for (i, j), vij in zip(todo, v, strict=True):
                self._memo[(keys[i], j)] = vij
            self.stats.evaluations += len({keys[i] for i, _ in todo})
            self.stats.cases += n
            self.stats.seconds += time.perf_counter() - t0
        out = np.array([[self._memo[(key, j)] for j in which] for key in keys])
        return out.reshape(len(x), len(which), 2)

    def __call__(self, x, extrapolate: bool = True) -> np.ndarray:
        """The mean over the approach cases (N, 2)."""
        return self.cases(x, extrapolate=extrapolate).mean(axis=1)


class CaptureTolerance:
    """Misalignment tolerance of designs: (N, 3) scale, lateral [m], tilt [rad].

    The largest centred rectangle with the approach budget's aspect inside the
    computed capture region (:func:`model.misalignment_tolerance`: contact phase
    with the joint's own stiffness and Eq. 8 damping, the study's chaser,
    interface and nominal approach velocities). Memoised on cells of
    ``10**-decimals`` of each parameter's range and computed at the cell's centre
    (k changes by well under 1 % inside a cell of 1e-3, against the bisection's
    own resolution of ``scale_max / 2**iterations``), so a design's value does not
    depend on the order designs are evaluated in.
    """

    def __init__(
        self,
        mass: model.MassProperties,
        interface: model.Interface,
        approach: dict,
        budget: tuple[float, float],
        lo: np.ndarray,
        hi: np.ndarray,
        *,
        points_per_edge: int,
        iterations: int,
        scale_max: float,
        thrust: float,
        loss_factor: float,
        decimals: int = 3,
    ):
        self.mass, self.interface, self.approach = mass, interface, dict(approach)
        self.budget = (float(budget[0]), float(budget[1]))
        self.lo = np.asarray(lo, float)
        self.span = np.where(np.asarray(hi, float) > self.lo, np.asarray(hi, float) - self.lo, 1.0)
        self.points_per_edge, self.iterations = int(points_per_edge), int(iterations)
        self.scale_max = float(scale_max)
        self.thrust, self.loss_factor = float(thrust), float(loss_factor)
        self.decimals = int(decimals)
        self._memo: dict[bytes, tuple[float, float, float]] = {}
        self.stats = FamilyStats()

    @property
    def resolution(self) -> float:
        """The bisection's step of the scale."""
        return self.scale_max / 2**self.iterations

    def cells(self, x) -> np.ndarray:
        """The memo cell of each design (N, 6), in units of the parameter ranges."""
        return np.round((np.atleast_2d(x) - self.lo) / self.span, self.decimals)

    def __call__(self, x, extrapolate: bool = True) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, float))
        cells = self.cells(x)
        keys = [c.tobytes() for c in cells]
        todo = _todo(keys, self._memo)
        if todo:
            t0 = time.perf_counter()
            centre = self.lo + cells[todo] * self.span
            tol = model.misalignment_tolerance(
                model.stiffness(centre, extrapolate=extrapolate),
                self.mass,
                self.interface,
                axial_velocity=self.approach["axial_velocity"],
                lateral_velocity=self.approach["lateral_velocity"],
                tilt_rate=self.approach["tilt_rate"],
                aspect=self.budget,
                points_per_edge=self.points_per_edge,
                iterations=self.iterations,
                scale_max=self.scale_max,
                loss_factor=self.loss_factor,
                thrust=self.thrust,
            )
            for j, i in enumerate(todo):
                self._memo[keys[i]] = (tol.scale[j], tol.lateral[j], tol.tilt[j])
            self.stats.evaluations += len(todo)
            self.stats.seconds += time.perf_counter() - t0
        return np.array([self._memo[key] for key in keys], float).reshape(len(x), 3)


class SurrogatePart:
    """A surrogate of an expensive part, with the part's own call: designs -> values.

    Both parts depend on a design only through its joint stiffness, so the surrogate
    (:class:`uq.surrogate.Surrogate`) works on ``features(x)`` (log k, the
    problem's :meth:`~optimise.problem.Problem.stiffness_features`). ``columns``
    turns its predictions into the part's columns (the tolerance's lateral and tilt
    are the scale times the budget).
    """

    def __init__(self, surrogate, features, columns=None):
        self.surrogate, self.features, self.columns = surrogate, features, columns

    @property
    def error(self) -> dict:
        return self.surrogate.error

    def __call__(self, x, extrapolate: bool = True) -> np.ndarray:
        y = self.surrogate(self.features(np.atleast_2d(x), extrapolate=extrapolate))
        return y if self.columns is None else self.columns(y)
