"""Probability of capture of a design under an approach dispersion (Monte Carlo).

The approach state at first contact (lateral offset, tilt, lateral and
closing speed, tilt rate) is drawn from the study's dispersion; each sample
runs the contact phase (:func:`model.capture`, no post-latch ringing) with
the design's joint, and P(capture) is the captured fraction with its Wilson
score interval. Samples use common random numbers (one seed for every
design), so designs are compared on the same approaches. Chunks run through
:func:`uq.parallel.map_chunks` on the study's backend.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

import model

from .analyze.robustness import wilson_interval
from .parallel import map_chunks
from .steps import Backend

__all__ = [
    "APPROACH_FIELDS",
    "CaptureProbability",
    "CaptureConstraint",
    "sample_approach",
    "capture_probability",
    "captured_counts",
]

#: The fields of :class:`model.Approach`, in its order.
APPROACH_FIELDS = ("lateral", "tilt", "lateral_velocity", "axial_velocity", "tilt_rate")


@dataclass(frozen=True)
class CaptureProbability:
    """P(capture) of one design: estimate, Wilson interval, counts.

    Attributes
    ----------
    probability : float
        Captured fraction of the samples.
    interval : (float, float)
        Wilson score interval at ``confidence``.
    captured, samples : int
    confidence : float
    seed : int
    seconds : float
    mean_contacts, p95_peak_contact_force : float
        Over the samples (number of contact episodes; peak contact force [N]).
    """

    probability: float
    interval: tuple[float, float]
    captured: int
    samples: int
    confidence: float
    seed: int
    seconds: float
    mean_contacts: float
    p95_peak_contact_force: float
    outcome_counts: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "probability": self.probability,
            "interval": list(self.interval),
            "captured": self.captured,
            "samples": self.samples,
            "confidence": self.confidence,
            "seed": self.seed,
            "seconds": self.seconds,
            "mean_contacts": self.mean_contacts,
            "p95_peak_contact_force_N": self.p95_peak_contact_force,
            "outcome_counts": self.outcome_counts,
        }

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame([self.to_dict() | {"interval": None}]).assign(
            low=self.interval[0], high=self.interval[1]
        )


def sample_approach(dispersion: dict, samples: int, seed: int) -> dict[str, np.ndarray]:
    """Draw ``samples`` approach states (SI); a float entry is held fixed."""
    rng = np.random.default_rng(seed)
    out = {}
    for name in APPROACH_FIELDS:
        d = dispersion[name]
        if isinstance(d, (int, float)):
            out[name] = np.full(samples, float(d))
        else:
            out[name] = np.asarray(d.rvs(size=samples, random_state=rng), float)
    return out


def _chunk(mass, interface, thrust, eta, k6, lat, tilt, vlat, vax, rate):
    """The contact phase of a chunk of cases: captured, contacts, peak force, outcome.

    ``k6`` is the joint's stiffness, (6,) for every case or (n, 6) one per case.
    """
    res = model.capture(
        model.Stiffness.from_array(np.broadcast_to(k6, (len(lat), 6))),
        mass,
        model.Approach(lat, tilt, vlat, vax, rate),
        interface,
        thrust=thrust,
        loss_factor=eta,
        post_latch=False,
        squeeze=False,
    )
    return res.captured, res.n_contacts, res.peak_contact_force, res.outcome


def _cases(k6, approach, mass, interface, thrust, loss_factor, backend, chunk):
    """Run the cases (the (S,) arrays of ``approach``, :data:`APPROACH_FIELDS` order) in
    chunks on ``backend``; the per-case arrays of :func:`_chunk`, concatenated.

    ``k6`` (6,) is one joint for every case (sent once per chunk); (S, 6) one joint per
    case (chunked with the approaches).
    """
    bk = backend or Backend()
    extra = (mass, interface, thrust, float(loss_factor))
    cols = [approach[f] for f in APPROACH_FIELDS]
    if k6.ndim == 1:
        extra += (k6,)
    else:
        cols.insert(0, k6)
    parts = map_chunks(
        _chunk,
        cols,
        chunk=chunk,
        backend_name=bk.name,
        workers=bk.workers,
        scheduler=bk.scheduler,
        extra=extra,
    )
    return [np.concatenate([p[j] for p in parts]) for j in range(4)]


def captured_counts(
    X,
    mass: model.MassProperties,
    interface: model.Interface,
    approach: dict[str, np.ndarray],
    *,
    thrust: float = 0.076,
    loss_factor: float = 0.15,
    backend: Backend | None = None,
    chunk: int = 256,
) -> np.ndarray:
    """Captured counts of N designs (N, 6) SI on the same S approach samples (CRN).

    ``approach`` holds (S,) arrays per :data:`APPROACH_FIELDS` (e.g. from
    :func:`sample_approach`). All N x S contact cases run as one batch of rows
    (design-major) through :func:`uq.parallel.map_chunks`; per case the same
    call as :func:`capture_probability`, so the counts equal its ``captured``.
    """
    X = np.atleast_2d(np.asarray(X, float))
    n = len(X)
    S = len(approach[APPROACH_FIELDS[0]])
    k6 = model.stiffness(X, extrapolate=True).as_array().reshape(n, 6)
    k6rows = np.repeat(k6, S, axis=0)  # design-major: n x S cases
    rows = {f: np.tile(approach[f], n) for f in APPROACH_FIELDS}
    cap = _cases(k6rows, rows, mass, interface, thrust, loss_factor, backend, chunk)[0]
    return cap.reshape(n, S).sum(axis=1).astype(int)


class CaptureConstraint:
    """P(capture) >= a limit as a search constraint, on common random numbers.

    The S approach samples are drawn once (``seed``) and reused for every
    design, so P(capture) is a deterministic function of the design: the
    search sees no sampling noise (it is piecewise constant, a step of 1/S
    where one sample's outcome changes). ``g = (min_probability - P) /
    min_probability``, feasible when <= 0. Memoised on a key the caller gives
    (a cell of the design space).

    Parameters
    ----------
    mass, interface, dispersion, samples, seed, thrust, loss_factor, backend
        As :func:`capture_probability` (the same samples for the same seed).
    min_probability : float
        The limit, in (0, 1).
    confidence : float
        Of the Wilson interval reported by :meth:`describe`.
    search_samples : int, optional
        The search's constraint :meth:`g` uses the first ``search_samples`` of the
        S approaches (cost); :meth:`describe` always counts all S, so the
        reported P(capture) is the one the capture step reports. Default: all S.
    """

    def __init__(
        self,
        mass: model.MassProperties,
        interface: model.Interface,
        dispersion: dict,
        samples: int,
        min_probability: float,
        *,
        seed: int = 0,
        thrust: float = 0.076,
        loss_factor: float = 0.15,
        confidence: float = 0.95,
        backend: Backend | None = None,
        search_samples: int | None = None,
    ):
        if not 0.0 < min_probability < 1.0:
            raise ValueError(f"min_probability = {min_probability}; allowed: (0, 1)")
        self.mass, self.interface = mass, interface
        self.samples, self.seed = int(samples), int(seed)
        self.min_probability = float(min_probability)
        self.thrust, self.loss_factor = float(thrust), float(loss_factor)
        self.confidence = confidence
        self.backend = backend
        self.approach = sample_approach(dispersion, self.samples, self.seed)
        ns = self.samples if search_samples is None else int(search_samples)
        if not 1 <= ns <= self.samples:
            raise ValueError(f"search_samples = {ns}; allowed: [1, samples = {self.samples}]")
        self.search_samples = ns
        self._search = {f: v[:ns] for f, v in self.approach.items()}
        self._cache: dict[bytes, int] = {}
        self._full: dict[bytes, int] = {}
        self.evaluations = 0
        self.seconds = 0.0

    def counts(self, X, keys: list[bytes] | None = None, full: bool = False) -> np.ndarray:
        """Captured counts (N,) of designs X (N, 6) on the search samples (all S when
        ``full``), memoised on ``keys``."""
        X = np.atleast_2d(np.asarray(X, float))
        keys = keys if keys is not None else [xi.tobytes() for xi in X]
        cache = self._full if full or self.search_samples == self.samples else self._cache
        approach = self.approach if cache is self._full else self._search
        todo, seen = [], set()
        for i, key in enumerate(keys):
            if key not in cache and key not in seen:
                todo.append(i)
                seen.add(key)
        if todo:
            t0 = time.perf_counter()
            c = captured_counts(
                X[todo],
                self.mass,
                self.interface,
                approach,
                thrust=self.thrust,
                loss_factor=self.loss_factor,
                backend=self.backend,
            )
            for j, i in enumerate(todo):
                cache[keys[i]] = int(c[j])
            self.evaluations += len(todo)
            self.seconds += time.perf_counter() - t0
        return np.array([cache[k] for k in keys], int)

    def cached(self, key: bytes) -> bool:
        """Whether the search constraint of this memo cell is known."""
        return key in (self._full if self.search_samples == self.samples else self._cache)

    def g(self, X, keys: list[bytes] | None = None) -> np.ndarray:
        """Normalised constraint ``(min_probability - P) / min_probability`` (N,), P on
        the search samples."""
        p = self.counts(X, keys) / self.search_samples
        return (self.min_probability - p) / self.min_probability

    def describe(self, x, key: bytes | None = None) -> dict:
        """P(capture) of one design with its Wilson interval, and whether it binds."""
        k = int(
            self.counts(np.asarray(x, float)[None], None if key is None else [key], full=True)[0]
        )
        ks = int(self.counts(np.asarray(x, float)[None], None if key is None else [key])[0])
        lo, hi = wilson_interval(k, self.samples, self.confidence)
        p = k / self.samples
        step = 1.0 / self.samples
        return {
            "probability": p,
            "interval": [float(lo), float(hi)],
            "confidence": self.confidence,
            "captured": k,
            "samples": self.samples,
            "seed": self.seed,
            "min_probability": self.min_probability,
            "g": (self.min_probability - p) / self.min_probability,
            "meets_min_probability": bool(p >= self.min_probability),
            # binding: within one sample's outcome of the limit
            "binds": bool(abs(p - self.min_probability) <= step),
            "margin_samples": int(k - np.ceil(self.min_probability * self.samples - 1e-9)),
            "search_samples": self.search_samples,
            "search_probability": ks / self.search_samples,
            "evaluations": self.evaluations,
            "seconds": self.seconds,
        }


def capture_probability(
    x,
    mass: model.MassProperties,
    interface: model.Interface,
    dispersion: dict,
    samples: int,
    *,
    seed: int = 0,
    thrust: float = 0.076,
    loss_factor: float = 0.15,
    confidence: float = 0.95,
    backend: Backend | None = None,
    chunk: int = 256,
) -> CaptureProbability:
    """P(capture) of design ``x`` (6,) SI under ``dispersion`` (name -> scipy dist or float).

    Parameters
    ----------
    x : (6,) design (SI), through the chi-estimator (Eq. 13-16), extrapolated if needed.
    mass, interface : the chaser and the probe-drogue.
    dispersion : dict
        Per :data:`APPROACH_FIELDS`: a frozen scipy.stats distribution (SI) or a fixed value.
    samples, seed : Monte-Carlo size and seed (common random numbers).
    thrust, loss_factor : as :func:`model.capture` (Eq. 8 damping with the joint's own k).
    backend : where chunks run (:func:`uq.parallel.map_chunks`), default sequential.
    chunk : rows per chunk (contact cases are ~1e3/s: small chunks keep workers busy).
    """
    t0 = time.perf_counter()
    a = sample_approach(dispersion, samples, seed)
    k6 = model.stiffness(np.asarray(x, float), extrapolate=True).as_array().reshape(-1)
    cap, nc, pf, oc = _cases(k6, a, mass, interface, thrust, loss_factor, backend, chunk)
    k = int(cap.sum())
    lo, hi = wilson_interval(k, samples, confidence)
    vals, cnt = np.unique(oc.astype(str), return_counts=True)
    return CaptureProbability(
        probability=k / samples,
        interval=(float(lo), float(hi)),
        captured=k,
        samples=int(samples),
        confidence=confidence,
        seed=int(seed),
        seconds=time.perf_counter() - t0,
        mean_contacts=float(np.mean(nc)),
        p95_peak_contact_force=float(np.quantile(pf, 0.95)),
        outcome_counts={str(v): int(c) for v, c in zip(vals, cnt, strict=True)},
    )
