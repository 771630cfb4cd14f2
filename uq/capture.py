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

__all__ = ["APPROACH_FIELDS", "CaptureProbability", "sample_approach", "capture_probability"]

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


def _chunk(k6, mass, interface, thrust, eta, lat, tilt, vlat, vax, rate):
    n = len(lat)
    res = model.capture(
        model.Stiffness.from_array(np.repeat(k6[None, :], n, axis=0)),
        mass,
        model.Approach(lat, tilt, vlat, vax, rate),
        interface,
        thrust=thrust,
        loss_factor=eta,
        post_latch=False,
        squeeze=False,
    )
    return res.captured, res.n_contacts, res.peak_contact_force, res.outcome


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
    bk = backend or Backend()
    a = sample_approach(dispersion, samples, seed)
    k6 = model.stiffness(np.asarray(x, float), extrapolate=True).as_array().reshape(-1)
    parts = map_chunks(
        _chunk,
        [a[f] for f in APPROACH_FIELDS],
        chunk=chunk,
        backend_name=bk.name,
        workers=bk.workers,
        scheduler=bk.scheduler,
        extra=(k6, mass, interface, thrust, float(loss_factor)),
    )
    cap = np.concatenate([p[0] for p in parts])
    nc = np.concatenate([p[1] for p in parts])
    pf = np.concatenate([p[2] for p in parts])
    oc = np.concatenate([p[3] for p in parts])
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
