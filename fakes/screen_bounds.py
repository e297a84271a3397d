"""Where a primitive can appear in the image: pixel bounds of its projection, so it is intersected only there.

The renderer ray-casts each object only inside these bounds; they must contain every pixel the
object can hit (a too-small box would cut it), and be tight enough that a panel beside the robot does
not cost a full-frame intersection.
"""

from __future__ import annotations

import math

import numpy as np

from core.types import Intrinsics

NEAR = 0.01  # m
CLIP = 1e-6  # m: the primitives hit only at depths past their epsilon (fakes.shapes), so nothing nearer is drawn


def corners(kind: str, params) -> np.ndarray:
    """Vertices (world, m) of a convex hull around one primitive: a panel's four, else its bounding box's eight."""
    if kind == "panel":
        p0, p1, z0, z1 = params
        return np.array([(p0[0], p0[1], z0), (p0[0], p0[1], z1), (p1[0], p1[1], z0), (p1[0], p1[1], z1)], float)
    if kind == "box":
        lo, hi = params
    elif kind == "cylinder":
        cx, cy, r, z0, z1 = params
        lo, hi = (cx - r, cy - r, z0), (cx + r, cy + r, z1)
    else:  # sphere (c, r) and disc (c, n, r): the cube around the sphere
        c, r = params[0], params[-1]
        lo, hi = tuple(c[k] - r for k in range(3)), tuple(c[k] + r for k in range(3))
    return np.array([(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])], float)



def hull_box(cam, fwd, right, down, intr: Intrinsics, corners: np.ndarray, width: int, height: int):
    """Pixel bounds [x0, x1) x [y0, y1) of the projection of a convex hull of `corners` (world, m), or None.

    Why: a bounding sphere's box is loose for a long panel or a tall cylinder, and when the sphere
    reaches behind the camera it can only say "the whole image", so an obstacle beside the robot
    cost a full-frame intersection. Here the hull is clipped at the depth below which nothing is
    drawn (every vertex in front, and each crossing of the clip plane on a segment between two
    vertices), which bounds every pixel the shape can hit.
    """
    # in plain floats: eight points or fewer, where numpy's per-call cost was most of the work
    ox, oy, oz = cam.x, cam.y, cam.z
    cc = []
    for x, y, z in np.asarray(corners, float).tolist():
        vx, vy, vz = x - ox, y - oy, z - oz
        cc.append((vx * right[0] + vy * right[1] + vz * right[2], vx * down[0] + vy * down[1] + vz * down[2],
                   vx * fwd[0] + vy * fwd[1] + vz * fwd[2]))
    pts = [p for p in cc if p[2] > CLIP]
    if not pts:
        return None
    if len(pts) < len(cc):
        n = len(cc)
        for i in range(n):
            for j in range(i + 1, n):
                pi, pj = cc[i], cc[j]
                if (pi[2] - CLIP) * (pj[2] - CLIP) < 0.0:
                    f = (CLIP - pi[2]) / (pj[2] - pi[2])
                    pts.append((pi[0] + f * (pj[0] - pi[0]), pi[1] + f * (pj[1] - pi[1]), CLIP))
    u = [intr.cx + intr.fx * p[0] / p[2] for p in pts]
    w = [intr.cy + intr.fy * p[1] / p[2] for p in pts]
    u0, u1, v0, v1 = min(u), max(u), min(w), max(w)
    if u1 < -2 or v1 < -2 or u0 > width + 1 or v0 > height + 1:
        return None
    x0, x1 = max(0, int(math.floor(u0)) - 1), min(width, int(math.ceil(u1)) + 2)
    y0, y1 = max(0, int(math.floor(v0)) - 1), min(height, int(math.ceil(v1)) + 2)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, y0, x1, y1



def screen_box(cam, fwd, right, down, intr: Intrinsics, centre, radius: float, width: int, height: int):
    """Pixel bounds [x0, x1) x [y0, y1) that contain a sphere's projection (whole image if it is very near)."""
    v = (centre[0] - cam.x, centre[1] - cam.y, centre[2] - cam.z)
    zc = v[0] * fwd[0] + v[1] * fwd[1] + v[2] * fwd[2]
    if zc + radius <= NEAR:
        return None  # wholly behind the camera
    if zc - radius <= NEAR:
        return 0, 0, width, height
    xc = v[0] * right[0] + v[1] * right[1] + v[2] * right[2]
    yc = v[0] * down[0] + v[1] * down[1] + v[2] * down[2]
    near, far = zc - radius, zc + radius
    u0 = intr.cx + intr.fx * min((xc - radius) / near, (xc - radius) / far)
    u1 = intr.cx + intr.fx * max((xc + radius) / near, (xc + radius) / far)
    v0 = intr.cy + intr.fy * min((yc - radius) / near, (yc - radius) / far)
    v1 = intr.cy + intr.fy * max((yc + radius) / near, (yc + radius) / far)
    x0, x1 = max(0, int(math.floor(u0)) - 1), min(width, int(math.ceil(u1)) + 2)
    y0, y1 = max(0, int(math.floor(v0)) - 1), min(height, int(math.ceil(v1)) + 2)
    if x0 >= x1 or y0 >= y1:
        return None
    return x0, y0, x1, y1

