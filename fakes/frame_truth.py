"""Ground truth of a rendered frame: where each target is in the image and in the world."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from core.types import Intrinsics
from fakes.kinematics import wrap_angle
from fakes.screen_bounds import NEAR
from fakes.world import CameraPose


@dataclass(frozen=True)
class TargetPixels:
    """One target in one frame. `box` (x, y, w, h) bounds its visible pixels (None: none visible);
    `centre` (u, v) is its true centre projected (None: behind the camera); `distance` m camera to
    centre; `bearing` rad relative to the robot heading and `camera_bearing` relative to the optical
    axis (+ left); `visible_fraction` of its in-image silhouette not hidden by something nearer.
    For a person the coloured shirt (torso) is the target part. `speed` (m/s) is how fast it moves
    over the floor at capture, `x`/`y` where it is in the world (m)."""

    name: str
    box: tuple[int, int, int, int] | None
    centre: tuple[float, float] | None
    distance: float
    bearing: float
    camera_bearing: float
    visible_fraction: float
    pixels: int
    speed: float = 0.0
    x: float = 0.0
    y: float = 0.0


@dataclass(frozen=True)
class FrameTruth:
    """Ground truth of one rendered frame, carried in `Frame.truth`."""

    timestamp: float
    camera: CameraPose
    targets: tuple[TargetPixels, ...]

    def target(self, name_or_index: str | int = 0) -> TargetPixels:
        if isinstance(name_or_index, int):
            return self.targets[name_or_index]
        for t in self.targets:
            if t.name == name_or_index:
                return t
        raise KeyError(f"no target named {name_or_index!r} in this frame")



def _extremes(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows, cols) of each row's first and last set pixel and each column's top and bottom one."""
    h, w = mask.shape
    r = np.flatnonzero(mask.any(axis=1))
    c = np.flatnonzero(mask.any(axis=0))
    left, right = mask[r].argmax(axis=1), w - 1 - mask[r, ::-1].argmax(axis=1)
    top, bottom = mask[:, c].argmax(axis=0), h - 1 - mask[::-1, c].argmax(axis=0)
    return np.concatenate([r, r, top, bottom]), np.concatenate([left, right, c, c])


def frame_truth(scene, fwd, right, down, intr: Intrinsics, ids: np.ndarray, target_ids: dict,
                distort: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
                distort_monotone: bool = False) -> FrameTruth:
    """Each target's box and centre in the image (through the lens's `distort` of ideal pixel positions, if
    any), its distance and bearings, from the id buffer the renderer drew (ideal, undistorted pixels).

    `distort_monotone` says the lens keeps every row's pixels in order across and every column's down
    (`Lens.monotone`): the silhouette's box is then where the lens puts its rows' and columns' end pixels,
    the same box as from all of its pixels, at a fraction of the work.
    """
    cam = scene.camera
    out = []
    for i, tg in enumerate(scene.targets):
        v = (tg.x - cam.x, tg.y - cam.y, tg.z - cam.z)
        zc = v[0] * fwd[0] + v[1] * fwd[1] + v[2] * fwd[2]
        centre = None
        if zc > NEAR:
            xc = v[0] * right[0] + v[1] * right[1] + v[2] * right[2]
            yc = v[0] * down[0] + v[1] * down[1] + v[2] * down[2]
            centre = (intr.cx + intr.fx * xc / zc, intr.cy + intr.fy * yc / zc)
            if distort is not None:
                cu, cv = distort(np.array(centre[0]), np.array(centre[1]))
                centre = (float(cu), float(cv))
        box, frac, npx = None, 0.0, 0
        if i in target_ids:
            oid, x0, y0, x1, y1, sil = target_ids[i]
            mask = ids[y0:y1, x0:x1] == oid
            npx = int(np.count_nonzero(mask))
            if npx and distort is not None:  # where the lens puts the silhouette's pixels
                ys, xs = _extremes(mask) if distort_monotone else np.nonzero(mask)
                us, vs = distort(xs + x0, ys + y0)
                bx0 = min(max(int(np.rint(us.min())), 0), intr.width - 1)
                by0 = min(max(int(np.rint(vs.min())), 0), intr.height - 1)
                bx1 = min(max(int(np.rint(us.max())), bx0), intr.width - 1)
                by1 = min(max(int(np.rint(vs.max())), by0), intr.height - 1)
                box = (bx0, by0, bx1 - bx0 + 1, by1 - by0 + 1)
            elif npx:
                rows = np.flatnonzero(mask.any(axis=1))
                cols = np.flatnonzero(mask.any(axis=0))
                box = (x0 + int(cols[0]), y0 + int(rows[0]), int(cols[-1] - cols[0] + 1),
                       int(rows[-1] - rows[0] + 1))
            frac = npx / sil if sil else 0.0
        bearing = wrap_angle(math.atan2(v[1], v[0]) - scene.body_theta)
        out.append(TargetPixels(tg.name, box, centre, math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2), bearing,
                                wrap_angle(math.atan2(v[1], v[0]) - cam.yaw), frac, npx, tg.speed, tg.x, tg.y))
    return FrameTruth(scene.time, cam, tuple(out))
