"""Constant-velocity Kalman filter per target, and optimal gated assignment of detections to tracks.

Seed 003 gives each object a Kalman filter and hands detections out greedily,
nearest first; with two similar objects close together that swaps
identities. Here the whole detection-to-track matching is solved at once
(Hungarian algorithm, `scipy.optimize.linear_sum_assignment`) on the
Mahalanobis distance under each track's predicted covariance, and pairs
outside a chi-square gate are never matched, so a far blob starts a new
track instead of yanking an old one. The cost also weighs how far a blob's
area is from the track's, so when two same-coloured targets part after a
crossing each track takes the blob of its own size (a nearer twin is bigger).
"""

from __future__ import annotations

import logging
import math
from typing import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from vision.config import KalmanConfig, WindowConfig
from vision.predictive import INF, Track
from vision.types import Detection

log = logging.getLogger(__name__)

# Spread of a target's log area between frames (shading, noise, partial views): a blob twice or half
# the track's area costs (ln 2 / 0.35)^2 = 3.9, as much as a 2-sigma position residual.
AREA_LOG_SIGMA = 0.35


def assign(cost: np.ndarray) -> list[tuple[int, int]]:
    """Minimum-total-cost (row, column) pairs; INF entries are forbidden and never returned.

    Optimal (Hungarian, SciPy's linear_sum_assignment): seed 003's greedy
    nearest-first hand-out swaps identities when two tracks compete for one blob.
    """
    cost = np.asarray(cost, dtype=float)
    if cost.size == 0:
        return []
    finite = np.isfinite(cost)
    if not finite.any():
        return []
    # Forbidden pairs get a cost no allowed assignment set can reach, then are dropped.
    big = (np.abs(cost[finite]).max() + 1.0) * (min(cost.shape) + 1)
    rows, cols = linear_sum_assignment(np.where(finite, cost, big))
    pairs = zip(rows.tolist(), cols.tolist())
    return [(r, c) for r, c in pairs if finite[r, c]]


def cost_matrix(tracks: Sequence[Track], detections: Sequence[Detection]) -> np.ndarray:
    """tracks x detections matrix of each track's own (gated) cost."""
    out = np.full((len(tracks), len(detections)), INF)
    for i, tr in enumerate(tracks):
        for j, d in enumerate(detections):
            out[i, j] = tr.cost(d)
    return out


def area_cost(track_area: float, det_area: float) -> float:
    """Squared log-area residual in units of AREA_LOG_SIGMA: identity by size, symmetric in scale."""
    if track_area <= 0.0 or det_area <= 0.0:
        return 0.0
    r = math.log(det_area / track_area) / AREA_LOG_SIGMA
    return r * r


class KalmanTrack(Track):
    """State x, y (px), vx, vy (px/s); white-noise-acceleration process model."""

    def __init__(self, track_id: int, det: Detection, t: float, width: int, height: int,
                 window: WindowConfig, kalman: KalmanConfig) -> None:
        super().__init__(track_id, det, t, width, height, window)
        self.cfg = kalman
        self.x = np.array([det.centroid[0], det.centroid[1], 0.0, 0.0])
        r = kalman.measurement_noise
        # Unknown initial velocity: allow up to about a frame width per second.
        self.P = np.diag([r * r, r * r, (width / 2.0) ** 2, (width / 2.0) ** 2])
        self.t = t

    @property
    def centroid(self) -> tuple[float, float]:
        return float(self.x[0]), float(self.x[1])

    @property
    def velocity(self) -> tuple[float, float]:
        return float(self.x[2]), float(self.x[3])

    def predict(self, t: float) -> None:
        dt = t - self.t
        if dt <= 0.0:
            return
        q = self.cfg.process_noise ** 2
        qa, qb, qc = q * dt ** 4 / 4.0, q * dt ** 3 / 2.0, q * dt ** 2
        x = self.x
        x[0] += dt * x[2]
        x[1] += dt * x[3]
        # P <- F P F^T + Q for F = [[I, dt I], [0, I]], written out (it runs for every track every frame) in
        # plain floats, the same operations in the same order as on the array, half the cost
        P = self.P.tolist()
        r0, r1, r2, r3 = P
        for j in range(4):
            r0[j] += dt * r2[j]
            r1[j] += dt * r3[j]
        for r in P:
            r[0] += dt * r[2]
            r[1] += dt * r[3]
        r0[0] += qa
        r1[1] += qa
        r0[2] += qb
        r2[0] += qb
        r1[3] += qb
        r3[1] += qb
        r2[2] += qc
        r3[3] += qc
        self.P[:] = P
        self.t = t

    def _innovation(self, det: Detection, inflate: float = 1.0) -> tuple[float, float, float, float, float]:
        """(zx, zy, Sxx, Sxy, Syy): residual and its 2x2 covariance, in plain floats (cheap per pair)."""
        r = self.cfg.measurement_noise ** 2 * inflate
        P = self.P
        return (det.centroid[0] - self.x[0], det.centroid[1] - self.x[1],
                P[0, 0] + r, P[0, 1], P[1, 1] + r)

    def _gated_innovation(self, det: Detection) -> tuple[float, float, float, float, float]:
        """The innovation with the size term added to its covariance: what the gate and the cost judge.

        The filter's own noise is in pixels whatever the target's size, so
        its gate is about 10 px wide for a 5 px ball and a 90 px one alike;
        the near ball's centroid moves 10-15 px in a frame from its shading,
        blur or a turn's roughly measured shift, and would be gated out while
        plainly seen. The update still uses the filter's own noise.
        """
        zx, zy, a, b, d = self._innovation(det)
        extra = (self.cfg.size_noise * math.sqrt(max(self.area, 0.0))) ** 2
        return zx, zy, a + extra, b, d + extra

    def mahalanobis2(self, det: Detection) -> float:
        zx, zy, a, b, d = self._gated_innovation(det)
        det_s = a * d - b * b
        return float((d * zx * zx - 2.0 * b * zx * zy + a * zy * zy) / det_s)

    def cost(self, det: Detection) -> float:
        zx, zy, a, b, d = self._gated_innovation(det)
        det_s = a * d - b * b
        d2 = (d * zx * zx - 2.0 * b * zx * zy + a * zy * zy) / det_s
        if d2 > self.cfg.gate:
            return INF
        # Log-likelihood form: a track that is very unsure does not win every match; plus the size term.
        return float(d2 + math.log(max(det_s, 1e-9)) + area_cost(self.area, det.area))

    def _update_model(self, det: Detection, t: float, inflate: float = 1.0) -> None:
        self.predict(t)
        zx, zy, a, b, d = self._innovation(det, inflate)
        det_s = a * d - b * b
        s_inv = np.array([[d, -b], [-b, a]]) / det_s
        PHt = self.P[:, :2]  # P H^T, as H picks the position rows
        K = PHt @ s_inv
        self.x = self.x + K @ np.array([zx, zy])
        self.P = self.P - K @ PHt.T

    def shift(self, dx: float, dy: float) -> None:
        super().shift(dx, dy)
        self.x[0] += dx
        self.x[1] += dy
