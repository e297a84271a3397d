"""Distance to a target (m): from its apparent size, from a fitted area table, or from an aligned depth image.

Three models, chosen by the config's `type`:

- ``size``: pinhole, Z = f * S / s for a target of known size S (seed 001
  follows a 165 mm circle) seen s pixels wide with focal length f pixels.
- ``table``: seed 002 measured blob area against distance (Table I) and fitted
  a neural network. Apparent area falls as 1/Z^2 for a rigid target, so the
  default model is Z = p * A^q, fitted by least squares on log Z = log p + q log A
  (two parameters, monotonic, extrapolates sanely to the 1 m follow distance,
  where the table has no point). On Table I: q = -0.42, leave-one-out mean
  |error| 1.15 m, RMS 1.68 m, worst 4.57 m (the 11 m point, whose area drops
  40 % from the 10 m one). The ``log`` model Z = p + q ln A fits Table I
  better (leave-one-out mean 0.51 m, RMS 0.60 m, worst 0.96 m) but reaches
  0 m at 97,500 px^2, about 1.5 m, so it cannot range a target closer than
  that. tests/vision/test_distance.py recomputes these numbers.
- ``depth``: the robust median of an aligned depth image (m) over the middle
  of the blob, ignoring 0 and NaN (no return) pixels (seed 001's RGB-D).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Literal, Sequence, Union

import numpy as np

from core.schema import field_meta
from core.types import Intrinsics
from vision.types import Detection, Rect

log = logging.getLogger(__name__)

# Seed 002, Table I: blob area (px^2) against distance (m) for its webcam and target.
SEED002_TABLE1_AREAS = [52198.0, 25162.0, 12365.0, 9682.0, 6788.0, 5053.0, 4223.0, 2881.0, 1305.0, 789.0]
SEED002_TABLE1_DISTANCES = [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0]


@dataclass
class SizeDistanceConfig:
    """Known target size through the pinhole model."""

    type: Literal["size"] = "size"
    size_m: float = field(default=0.165, metadata=field_meta("real size of the measured dimension (seed 001: 165 mm circle)", "m", gt=0, le=100))
    measure: Literal["diameter", "width", "height", "area"] = field(
        default="diameter", metadata=field_meta("diameter = larger box side, width/height = box side, area = equivalent-disc diameter"))


@dataclass
class TableDistanceConfig:
    """A fitted Z = a * A^b through measured (area px^2, distance m) points (default: seed 002 Table I)."""

    type: Literal["table"] = "table"
    areas: list[float] = field(default_factory=lambda: list(SEED002_TABLE1_AREAS), metadata=field_meta("blob areas measured", "px^2"))
    distances: list[float] = field(default_factory=lambda: list(SEED002_TABLE1_DISTANCES), metadata=field_meta("distance at each area", "m"))
    model: AreaModelKind = field(default="power", metadata=field_meta("power: Z = p A^q (default); log: Z = p + q ln A"))
    reference_width: int = field(default=0, metadata=field_meta("image width the table was measured at (0 = same as the camera)", "px", ge=0))

    def __post_init__(self) -> None:
        check_table(self.areas, self.distances)


@dataclass
class DepthDistanceConfig:
    """Median of the aligned depth image over the blob's middle."""

    type: Literal["depth"] = "depth"
    inner: float = field(default=0.5, metadata=field_meta("fraction of the box (each side) sampled, centred", "", gt=0, le=1))
    min_valid: float = field(default=0.1, metadata=field_meta("least fraction of sampled pixels with depth for an answer", "", ge=0, le=1))
    offset: float = field(default=0.0, metadata=field_meta("added to the depth reading: depth sees the target's near surface, "
                                                      "so a ball's radius here ranges its centre", "m", ge=-10, le=10))


DistanceConfig = Union[SizeDistanceConfig, TableDistanceConfig, DepthDistanceConfig]


def check_table(areas: Sequence[float], distances: Sequence[float]) -> None:
    """Raise ValueError naming the problem unless the table can be fitted."""
    if len(areas) != len(distances):
        raise ValueError(f"distance table: {len(areas)} areas but {len(distances)} distances, expected equal counts")
    if len(areas) < 2:
        raise ValueError(f"distance table: {len(areas)} point(s), expected at least 2")
    for i, (a, d) in enumerate(zip(areas, distances)):
        if not (math.isfinite(a) and a > 0):
            raise ValueError(f"distance table: areas[{i}] = {a}, expected a positive area in px^2")
        if not (math.isfinite(d) and d > 0):
            raise ValueError(f"distance table: distances[{i}] = {d}, expected a positive distance in m")
    if len(set(areas)) < 2:
        raise ValueError("distance table: all areas are equal, expected at least two different areas")


def distance_from_size(size_px: float, size_m: float, focal_px: float) -> float | None:
    """Pinhole range Z = f * S / s (m); None for a non-positive apparent size."""
    if size_px <= 0:
        return None
    return focal_px * size_m / size_px


AreaModelKind = Literal["power", "log"]


@dataclass(frozen=True)
class AreaDistanceModel:
    """Distance (m) from blob area (px^2): ``power`` Z = p * A^q, ``log`` Z = p + q ln A."""

    kind: AreaModelKind
    p: float
    q: float

    def predict(self, area_px2: float) -> float | None:
        """Metres, or None for a non-positive area or (log model) an area beyond where the fit reaches 0 m."""
        if not area_px2 > 0:
            return None
        z = self.p * area_px2 ** self.q if self.kind == "power" else self.p + self.q * math.log(area_px2)
        return z if z > 0 else None

    def area_at(self, distance_m: float) -> float:
        """Inverse: the area (px^2) the target has at `distance_m`."""
        if self.kind == "power":
            return (distance_m / self.p) ** (1.0 / self.q)
        return math.exp((distance_m - self.p) / self.q)


def fit_area_distance(areas: Sequence[float], distances: Sequence[float],
                      kind: AreaModelKind = "power") -> AreaDistanceModel:
    """Least squares fit (power: log Z on log A; log: Z on log A); raises ValueError on an unusable table."""
    check_table(areas, distances)
    if kind not in ("power", "log"):
        raise ValueError(f"distance table model {kind!r}, expected power or log")
    la, d = np.log(np.asarray(areas, float)), np.asarray(distances, float)
    if kind == "power":
        q, logp = np.polyfit(la, np.log(d), 1)
        return AreaDistanceModel("power", float(math.exp(logp)), float(q))
    q, p = np.polyfit(la, d, 1)
    return AreaDistanceModel("log", float(p), float(q))


@dataclass(frozen=True)
class LeaveOneOut:
    """Errors (predicted - measured, m) of the model refitted without each point in turn."""

    errors: tuple[float, ...]

    @property
    def mean_abs(self) -> float:
        return float(np.mean(np.abs(self.errors)))

    @property
    def rms(self) -> float:
        return float(np.sqrt(np.mean(np.square(self.errors))))

    @property
    def max_abs(self) -> float:
        return float(np.max(np.abs(self.errors)))


def leave_one_out(areas: Sequence[float], distances: Sequence[float], kind: AreaModelKind = "power") -> LeaveOneOut:
    """How well the table model predicts a point it has not seen (needs >= 3 points)."""
    check_table(areas, distances)
    if len(areas) < 3:
        raise ValueError("leave-one-out: expected at least 3 points")
    errs = []
    for i in range(len(areas)):
        rest_a = [a for j, a in enumerate(areas) if j != i]
        rest_d = [d for j, d in enumerate(distances) if j != i]
        z = fit_area_distance(rest_a, rest_d, kind).predict(areas[i])
        errs.append((0.0 if z is None else z) - float(distances[i]))
    return LeaveOneOut(tuple(errs))


def parse_area_distance_csv(text: str, source: str = "table") -> tuple[list[float], list[float]]:
    """Parse `area_px2,distance_m` CSV text (header required) into two lists; errors name the line."""
    numbered = [(n, [c.strip() for c in line.split(",")]) for n, line in enumerate(text.lstrip("\ufeff").splitlines(), start=1)
                if line.strip()]
    if not numbered:
        raise ValueError(f"{source}: empty, expected a header `area_px2,distance_m` and rows")
    hn, header = numbered[0]
    if header[:2] != ["area_px2", "distance_m"]:
        raise ValueError(f"{source}: line {hn}: header {','.join(header)!r}, expected 'area_px2,distance_m'")
    areas, dists = [], []
    for n, r in numbered[1:]:
        if len(r) < 2:
            raise ValueError(f"{source}: line {n}: {len(r)} column(s), expected 2 (area_px2,distance_m)")
        try:
            a, d = float(r[0]), float(r[1])
        except ValueError:
            raise ValueError(f"{source}: line {n}: {','.join(r)!r} is not two numbers") from None
        areas.append(a)
        dists.append(d)
    try:
        check_table(areas, dists)
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from None
    return areas, dists


def distance_from_depth(depth: np.ndarray, box: Rect, inner: float = 0.5, min_valid: float = 0.1,
                        mask: np.ndarray | None = None) -> float | None:
    """Median depth (m) over the middle `inner` of `box` (full-frame px), skipping 0/NaN/inf; None if too few.

    `mask`, if given, is full-frame (nonzero = blob) and further limits the pixels used.
    """
    h, w = depth.shape[:2]
    dw, dh = box.w * (1 - inner) / 2.0, box.h * (1 - inner) / 2.0
    r = Rect(int(round(box.x + dw)), int(round(box.y + dh)), max(1, int(round(box.w * inner))),
             max(1, int(round(box.h * inner)))).clip(w, h)
    if r.empty:
        return None
    patch = depth[r.y:r.y + r.h, r.x:r.x + r.w].astype(np.float32, copy=False)
    good = np.isfinite(patch) & (patch > 0)
    if mask is not None:
        good &= mask[r.y:r.y + r.h, r.x:r.x + r.w] != 0
    n = int(np.count_nonzero(good))
    if n == 0 or n < min_valid * patch.size:
        return None
    return float(np.median(patch[good]))


def apparent_size(det: Detection, measure: str) -> float:
    """The detection's size in pixels for the `size` model's `measure`."""
    if measure == "width":
        return float(det.box.w)
    if measure == "height":
        return float(det.box.h)
    if measure == "area":
        return 2.0 * math.sqrt(max(det.area, 0.0) / math.pi)
    return float(max(det.box.w, det.box.h))


def cut_disc_diameter(box: Rect, width: int, height: int) -> float | None:
    """A round target's diameter (px) from a box the frame's edge cuts on one side; None when it is not cut.

    Cut by the top or bottom edge, the box's width is a chord and its height
    the segment's height h: with more than half the disc in view (h >= w/2)
    the width is the diameter; with less, the circle through the chord's
    ends and the segment's top has diameter (w^2/4 + h^2) / h. The larger
    side (`measure: diameter`) would read such a ball too small, so too far,
    and a follower would drive on toward a ball that is under its camera.
    A box cut on two sides (a corner) or on neither gives None.
    """
    rows = box.y <= 0 or box.y + box.h >= height
    cols = box.x <= 0 or box.x + box.w >= width
    if rows == cols:
        return None
    chord, cap = (box.w, box.h) if rows else (box.h, box.w)
    if cap <= 0 or chord <= 0:
        return None
    if 2 * cap >= chord:
        return float(max(chord, cap))
    return (chord * chord / 4.0 + cap * cap) / cap


class DistanceEstimator:
    """Applies one distance config to detections; `estimate` returns metres or None when the model cannot say."""

    def __init__(self, cfg: DistanceConfig) -> None:
        self.cfg = cfg
        self.model: AreaDistanceModel | None = None
        if isinstance(cfg, TableDistanceConfig):
            self.model = fit_area_distance(cfg.areas, cfg.distances, cfg.model)

    def estimate(self, det: Detection, cam: Intrinsics, depth: np.ndarray | None = None) -> float | None:
        c = self.cfg
        if isinstance(c, SizeDistanceConfig):
            s = apparent_size(det, c.measure)
            focal = cam.fy if (c.measure == "height" or (c.measure == "diameter" and det.box.h > det.box.w)) else cam.fx
            return distance_from_size(s, c.size_m, focal)
        if isinstance(c, TableDistanceConfig):
            assert self.model is not None
            area = det.area
            if c.reference_width:
                area *= (c.reference_width / cam.width) ** 2
            return self.model.predict(area)
        if depth is None:
            return None
        d = distance_from_depth(depth, det.box, c.inner, c.min_valid)
        return None if d is None else d + c.offset
