"""Tracking a fleet of identical cars (seed 003, sections 4.3 and 7).

Each car keeps its identity by memory alone, since nothing tells two cars
apart: one MOSSE correlation filter (correlation.py, the seed's choice) and
one constant-velocity Kalman filter on the table per car. Each frame:

1. the grey frame is thresholded once;
2. each car's Kalman filter predicts where it is; its MOSSE filter
   correlates there and its peak-to-sidelobe ratio says whether the car is
   still plainly there or the track is doubtful;
3. only the windows around the cars (widened for doubtful tracks, and
   growing by the top speed for lost ones) are filled and searched for
   car-shaped blobs, touching cars split between their predictions, so the
   cost follows the fleet size and not the image size;
4. predictions and blobs are matched by the optimal (Hungarian) assignment
   under a distance gate (vision.kalman.assign), which is what keeps two
   touching twins from swapping names where the seed's nearest-first
   matching could;
5. a matched car updates its filters; a car without a blob this frame is
   reported "not seen" (never a guess) and after `lost_after` frames it is
   lost: its search window grows at the top speed from where it was last
   seen, so it is taken up again the first frame it shows, well within 1 s.

Positions are measured as blob centroids (precise to a fraction of a pixel)
rather than correlation peaks, which drift (the seed's Table 5.3 note); the
filter re-learns at the centroid, which pulls it back.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from vision.kalman import assign
from vision.overhead.calibrate import Homography
from vision.overhead.correlation import CarFilter
from vision.overhead.detect import Blob, CarSize, blobs, fill, refine, threshold
from vision.overhead.motion import CarKalman
from vision.overhead.orientation import nearest_direction, static_heading, wrap
from vision.overhead.report import CarReport

log = logging.getLogger(__name__)

INF = math.inf


class IdentificationError(ValueError):
    """The number of cars found does not match the names the controller sent."""


@dataclass(frozen=True)
class FleetConfig:
    """Tracker settings; lengths in metres on the table unless said otherwise."""

    threshold: int = 110         # grey level above which a pixel is a real object (seed 003, section 4.1)
    dilate: int = 0              # 3x3 dilations before closing (the seed dilates; 0 keeps touching cars apart longer)
    close: int = 7               # closing ellipse, px: fills the windscreen (also where it reaches the sides)
    car_length: float = 0.040    # m
    car_width: float = 0.022     # m
    max_speed: float = 0.3       # m/s, the micro cars' top speed (seed 003, Table 3.2 R7)
    stop_speed: float = 0.01     # m/s: below it orientation is static (seed 003, section 7)
    window: float = 1.1          # half-side of a car's search window, in car lengths
    gate: float = 0.6            # largest prediction-to-blob distance, in car lengths
    lost_after: int = 3          # frames without a blob before the track is lost
    psr_doubt: float = 6.0       # MOSSE peak-to-sidelobe ratio below which a track is doubtful
    meas_noise: float = 0.0006   # m, one-sigma centroid noise
    accel: float = 0.05          # Kalman white-acceleration density, m^2/s^3
    dark_car: float = 170.0      # a car whose median grey is below this gets CLAHE for orientation
    filter_side: float = 2.0     # correlation patch side, in car lengths (the car in any orientation, and context)
    filter_sigma: float = 2.0    # px, width of the wanted correlation peak (Bolme et al.)
    filter_rate: float = 0.125   # learning rate (Bolme et al.)


@dataclass
class _Track:
    name: str
    kf: CarKalman
    filter: CarFilter
    heading: float            # table frame, rad
    t_seen: float
    last_px: tuple[float, float]
    misses: int = 0
    lost: bool = False
    static_due: bool = True   # static orientation wanted at the next clean blob
    pred_px: tuple[float, float] = (0.0, 0.0)
    doubtful: bool = False
    measured: tuple[float, float] = (0.0, 0.0)  # this frame's centroid on the table (m)


class FleetTracker:
    """Identify the cars once (left to right), then `step()` every frame."""

    def __init__(self, cfg: FleetConfig, homography: Homography, image_size: tuple[int, int]) -> None:
        self.cfg = cfg
        self.hom = homography
        self.width, self.height = image_size
        mpp = homography.metres_per_pixel(self.width / 2.0, self.height / 2.0)
        self.mpp = mpp
        self.size = CarSize(cfg.car_length / mpp, cfg.car_width / mpp)
        self.tracks: list[_Track] = []
        self._gray: np.ndarray | None = None
        self._mask: np.ndarray | None = None
        self.stats = {"frames": 0, "windows": 0, "window_px": 0, "static": 0, "reacquired": 0}

    # -- identification ---------------------------------------------------------------------------

    def identify(self, image: np.ndarray, names: Sequence[str], t: float) -> list[CarReport]:
        """Find every car in one frame and name them left to right along the table's x."""
        gray = _gray(image)
        found = blobs(fill(threshold(gray, self.cfg.threshold), self.cfg.dilate, self.cfg.close), self.size)
        if len(found) != len(names):
            raise IdentificationError(f"identification: the controller named {len(names)} cars "
                                      f"({', '.join(names)}) but {len(found)} car-shaped blobs are in view")
        for b in found:
            if not b.split:
                b.cx, b.cy = refine(gray, b, self.cfg.threshold)
        found.sort(key=lambda b: self.hom.to_table(b.cx, b.cy)[0])
        self.tracks = [self._new_track(name, gray, b, t) for name, b in zip(names, found)]
        return [self._report(tr, t, True) for tr in self.tracks]

    def _new_track(self, name: str, gray: np.ndarray, b: Blob, t: float) -> _Track:
        x, y = self.hom.to_table(b.cx, b.cy)
        kf = CarKalman(x, y, t, self.cfg.meas_noise, self.cfg.accel)
        tr = _Track(name, kf, self._filter(gray, b), 0.0, t, b.centre, measured=(x, y))
        tr.heading = self._static(gray, b)
        tr.static_due = False
        return tr

    def _filter(self, gray: np.ndarray, b: Blob) -> CarFilter:
        """A correlation filter on a square a little wider than a car (the seed's box), at the centroid."""
        side = int(round(self.cfg.filter_side * self.size.length))
        return CarFilter(gray, b.centre, side, self.cfg.filter_sigma, self.cfg.filter_rate)

    # -- every frame ------------------------------------------------------------------------------

    def step(self, image: np.ndarray, t: float) -> list[CarReport]:
        """Track every car into this frame; one report per car, in identification order."""
        if not self.tracks:
            raise IdentificationError("step() before identify(): the tracker knows no cars yet")
        cfg = self.cfg
        self.stats["frames"] += 1
        L = self.size.length
        rects: list[tuple[int, int, int, int]] = []
        for tr in self.tracks:
            tr.kf.predict(t)
            px = self.hom.to_image(*tr.kf.position)
            tr.pred_px = px
            if tr.lost:
                reach = L + 1.3 * cfg.max_speed * (t - tr.t_seen) / self.mpp
                rects.append(self._rect(tr.last_px, tr.last_px, reach))
            else:
                half = max(cfg.window * L * (2.0 if tr.doubtful else 1.0), tr.filter.n / 2.0 + 1.0)
                rects.append(self._rect(px, px, half))
        merged = _merge(rects)
        # Only the windows are converted to grey and thresholded (once per pixel per frame).
        gray, mask = self._buffers(image)
        for x0, y0, x1, y1 in merged:
            roi = image[y0:y1, x0:x1]
            g = cv2.cvtColor(roi, cv2.COLOR_BGR2GRAY) if roi.ndim == 3 else roi
            gray[y0:y1, x0:x1] = g
            cv2.threshold(g, cfg.threshold, 255, cv2.THRESH_BINARY, dst=mask[y0:y1, x0:x1])
        for tr in self.tracks:
            if not tr.lost:
                _, psr = tr.filter.track(gray, tr.pred_px)
                tr.doubtful = psr < cfg.psr_doubt
        found = self._search(mask, merged)
        self._match(gray, found, t)
        return [self._report(tr, t, tr.misses == 0) for tr in self.tracks]

    def _buffers(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h, w = image.shape[:2]
        if (w, h) != (self.width, self.height):
            raise ValueError(f"frame is {w}x{h} px, the tracker was set up for {self.width}x{self.height}")
        if self._gray is None:
            self._gray = np.zeros((h, w), np.uint8)
            self._mask = np.zeros((h, w), np.uint8)
        return self._gray, self._mask

    def _rect(self, a: tuple[float, float], b: tuple[float, float], half: float) -> tuple[int, int, int, int]:
        x0 = max(0, int(math.floor(min(a[0], b[0]) - half)))
        y0 = max(0, int(math.floor(min(a[1], b[1]) - half)))
        x1 = min(self.width, int(math.ceil(max(a[0], b[0]) + half)) + 1)
        y1 = min(self.height, int(math.ceil(max(a[1], b[1]) + half)) + 1)
        return x0, y0, x1, y1

    def _search(self, mask: np.ndarray, merged: list[tuple[int, int, int, int]]) -> list[Blob]:
        """Blobs in the windows (already merged where they overlap, so no blob is found twice)."""
        centres = [tr.pred_px for tr in self.tracks if not tr.lost]
        out: list[Blob] = []
        for x0, y0, x1, y1 in merged:
            sub = fill(mask[y0:y1, x0:x1], self.cfg.dilate, self.cfg.close)
            self.stats["windows"] += 1
            self.stats["window_px"] += (x1 - x0) * (y1 - y0)
            edge = x0 > 0 and y0 > 0 and x1 < self.width and y1 < self.height
            out.extend(blobs(sub, self.size, (x0, y0), centres, skip_border=edge))
        return out

    def _match(self, gray: np.ndarray, found: list[Blob], t: float) -> None:
        cfg = self.cfg
        L = self.size.length
        active = [tr for tr in self.tracks if not tr.lost]
        gate = cfg.gate * L
        cost = np.full((len(active), len(found)), INF)
        for i, tr in enumerate(active):
            g = gate * (1.5 if tr.doubtful or tr.misses else 1.0)
            for j, b in enumerate(found):
                d2 = (b.cx - tr.pred_px[0]) ** 2 + (b.cy - tr.pred_px[1]) ** 2
                if d2 <= g * g:
                    cost[i, j] = d2
        used: set[int] = set()
        matched: set[int] = set()
        for i, j in assign(cost):
            self._update(active[i], gray, found[j], t)
            used.add(j)
            matched.add(i)
        for i, tr in enumerate(active):
            if i not in matched:
                tr.misses += 1
                if tr.misses >= cfg.lost_after:
                    tr.lost = True
                    log.debug("%s lost at t=%.3f", tr.name, t)
        # Lost cars take up free blobs near where they were last seen (not ones an active car may own).
        lost = [tr for tr in self.tracks if tr.lost]
        free = [j for j in range(len(found)) if j not in used and not self._owned(found[j], gate)]
        if not lost or not free:
            return
        cost = np.full((len(lost), len(free)), INF)
        for i, tr in enumerate(lost):
            reach = L + 1.3 * cfg.max_speed * (t - tr.t_seen) / self.mpp
            for k, j in enumerate(free):
                b = found[j]
                d2 = (b.cx - tr.last_px[0]) ** 2 + (b.cy - tr.last_px[1]) ** 2
                if d2 <= reach * reach:
                    cost[i, k] = d2
        for i, k in assign(cost):
            tr, b = lost[i], found[free[k]]
            x, y = self.hom.to_table(b.cx, b.cy)
            tr.kf = CarKalman(x, y, t, cfg.meas_noise, cfg.accel)
            tr.filter = self._filter(gray, b)
            tr.lost = False
            tr.static_due = True
            self.stats["reacquired"] += 1
            log.debug("%s taken up again at t=%.3f", tr.name, t)
            self._update(tr, gray, b, t, fresh=True)

    def _owned(self, b: Blob, gate: float) -> bool:
        return any(not tr.lost and (b.cx - tr.pred_px[0]) ** 2 + (b.cy - tr.pred_px[1]) ** 2 <= gate * gate
                   for tr in self.tracks)

    def _update(self, tr: _Track, gray: np.ndarray, b: Blob, t: float, fresh: bool = False) -> None:
        cfg = self.cfg
        if not b.split:
            b.cx, b.cy = refine(gray, b, cfg.threshold)
        x, y = self.hom.to_table(b.cx, b.cy)
        if not fresh:
            tr.kf.update(x, y)
        tr.misses = 0
        tr.t_seen = t
        tr.measured = (x, y)
        tr.last_px = b.centre
        vx, vy = tr.kf.velocity
        speed = math.hypot(vx, vy)
        if not b.split:
            tr.filter.learn(gray, b.centre)
            axis = self._axis_to_table(b)
            if tr.static_due or speed < cfg.stop_speed:
                tr.heading = self._static(gray, b)
                tr.static_due = False
            elif speed < 3.0 * cfg.stop_speed:
                # Barely moving: the velocity's direction is mostly noise; keep the end we had.
                tr.heading = nearest_direction(axis, tr.heading)
            else:
                tr.heading = nearest_direction(axis, math.atan2(vy, vx))
        elif speed >= cfg.stop_speed:
            tr.heading = math.atan2(vy, vx)

    def _axis_to_table(self, b: Blob) -> float:
        J = self.hom.jacobian(b.cx, b.cy)
        d = J @ np.array([math.cos(b.axis), math.sin(b.axis)])
        return math.atan2(d[1], d[0])

    def _static(self, gray: np.ndarray, b: Blob) -> float:
        self.stats["static"] += 1
        h = static_heading(gray, b, self.cfg.dark_car)
        J = self.hom.jacobian(b.cx, b.cy)
        d = J @ np.array([math.cos(h), math.sin(h)])
        return wrap(math.atan2(d[1], d[0]))

    def _report(self, tr: _Track, t: float, seen: bool) -> CarReport:
        if not seen or tr.lost:
            return CarReport.unseen(tr.name, t)
        # Position: the centroid itself (a fraction of a pixel, no filter lag in turns);
        # velocity: the Kalman filter's, which smooths the centroid noise out.
        x, y = tr.measured
        vx, vy = tr.kf.velocity
        return CarReport(tr.name, t, x, y, tr.heading, vx, vy, True)


def _gray(image: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image


def _merge(rects: list[tuple[int, int, int, int]]) -> list[tuple[int, int, int, int]]:
    """Union overlapping rectangles until none overlap (a handful of windows: quadratic is fine)."""
    out = list(rects)
    changed = True
    while changed:
        changed = False
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                a, b = out[i], out[j]
                if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                    out[i] = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                    del out[j]
                    changed = True
                    break
            if changed:
                break
    return out
