"""Vectorised ray-primitive intersections for the renderer and line-of-sight checks.

Rays share one origin `o` (x, y, z) and come as three direction-component
arrays of any one shape (a block of pixels, or a single ray as shape (1,)).
Directions need not be unit length: the returned `t` is in units of the
direction vector, so with the renderer's rays (optical-axis component 1)
`t` is the depth along the optical axis. A miss is `inf`. Each function
also returns the surface normal components (unit length where hit) for
diffuse shading. World frame: x east, y north, z up, metres.
"""

from __future__ import annotations

import numpy as np

INF = np.float32(np.inf)
_EPS = 1e-6

Arr = np.ndarray
Hit = tuple[Arr, Arr, Arr, Arr]  # t, nx, ny, nz


def sphere(o, dx: Arr, dy: Arr, dz: Arr, c, r: float) -> Hit:
    """Nearest positive hit on a sphere of radius `r` at `c`.

    Normals are meaningful where `t` is finite (elsewhere they may be anything, NaN included), as for
    the cylinder: a miss is a NaN root, which every comparison rejects, so nothing is masked twice.
    """
    ox, oy, oz = o[0] - c[0], o[1] - c[1], o[2] - c[2]
    a = dx * dx + dy * dy + dz * dz
    b = ox * dx + oy * dy + oz * dz  # half of the usual b
    cc = ox * ox + oy * oy + oz * oz - r * r
    with np.errstate(invalid="ignore", over="ignore"):
        t = (-b - np.sqrt(b * b - a * cc)) / a  # NaN where the ray misses
        hit = t > _EPS
        inv_r = 1.0 / r
        nx, ny, nz = (ox + t * dx) * inv_r, (oy + t * dy) * inv_r, (oz + t * dz) * inv_r
    t[~hit] = INF
    return t, nx, ny, nz


def cylinder(o, dx: Arr, dy: Arr, dz: Arr, cx: float, cy: float, r: float, z0: float, z1: float) -> Hit:
    """Upright closed cylinder: side wall between z0 and z1, plus flat caps.

    Normals are meaningful where `t` is finite (elsewhere they may be anything, NaN included): a
    person's cylinders cover much of the frame up close, so the side and cap are computed once
    each and nothing is masked that a hit does not need.
    """
    ox, oy = o[0] - cx, o[1] - cy
    a = dx * dx + dy * dy
    b = ox * dx + oy * dy
    cc = ox * ox + oy * oy - r * r
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = b * b - a * cc
        ok = (disc >= 0.0) & (a > 1e-12)
        # where not ok the value is discarded below, so neither sqrt nor the division needs guarding
        t_side = (-b - np.sqrt(disc)) / a
        z_side = o[2] + t_side * dz
        ok &= (t_side > _EPS) & (z_side >= z0) & (z_side <= z1)
        t_side[~ok] = INF
        # Caps: the one facing the ray origin.
        zc = z1 if o[2] > z1 else (z0 if o[2] < z0 else None)
        if zc is not None:
            t_cap = (zc - o[2]) / dz
            px, py = ox + t_cap * dx, oy + t_cap * dy
            cap_ok = (t_cap > _EPS) & (px * px + py * py <= r * r)
            t_cap[~cap_ok] = INF
            use_cap = t_cap < t_side
            t = np.minimum(t_side, t_cap)
        else:
            use_cap = None
            t = t_side
        inv_r = 1.0 / r
        nx = (ox + t * dx) * inv_r
        ny = (oy + t * dy) * inv_r
    if use_cap is None:
        return t, nx, ny, np.zeros_like(t)
    nx[use_cap] = 0.0
    ny[use_cap] = 0.0
    nz = use_cap * np.float32(1.0 if zc == z1 else -1.0)
    return t, nx, ny, nz


def box(o, dx: Arr, dy: Arr, dz: Arr, lo, hi) -> Hit:
    """Axis-aligned box from corner `lo` to corner `hi`, hit from outside.

    Why per face rather than the slab method over all three axes: seen from a point outside, a face can
    be where a ray enters only if the point lies beyond that face's plane, so at most three faces (one
    per axis, often two) are intersected, each a plane hit and a range check on the other two axes; the
    entry point is where the slab method finds it (the largest such plane distance), with the same
    normal, at about half the array work. From inside the box nothing is hit, as before.
    """
    d = (dx, dy, dz)
    best = np.full(np.shape(dx), -INF, np.result_type(dx, np.float32))  # ray parameter of the entry, -inf: none
    nx, ny, nz = np.zeros_like(best), np.zeros_like(best), np.zeros_like(best)
    normal = (nx, ny, nz)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for k in range(3):
            if o[k] < lo[k]:
                plane, sign = lo[k], -1.0  # the face's outward normal points back at the origin
            elif o[k] > hi[k]:
                plane, sign = hi[k], 1.0
            else:
                continue  # between this axis' planes: neither face of it is an entry
            i, j = (k + 1) % 3, (k + 2) % 3
            t = (plane - o[k]) * (1.0 / d[k])
            pi = o[i] + t * d[i]
            pj = o[j] + t * d[j]
            ok = (t > _EPS) & (t > best) & (pi >= lo[i]) & (pi <= hi[i]) & (pj >= lo[j]) & (pj <= hi[j])
            np.copyto(best, t, where=ok)
            for m in range(3):  # an edge pixel entered through two faces keeps the later (as the slab method)
                np.copyto(normal[m], sign if m == k else 0.0, where=ok)
    t = np.where(best > 0.0, best, INF)
    return t, nx, ny, nz


def disc(o, dx: Arr, dy: Arr, dz: Arr, c, n, r: float) -> Hit:
    """Flat circle of radius `r` at `c` with unit normal `n` (seen from both sides)."""
    denom = dx * n[0] + dy * n[1] + dz * n[2]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # parallel rays: inf/nan, then a miss
        t = ((c[0] - o[0]) * n[0] + (c[1] - o[1]) * n[1] + (c[2] - o[2]) * n[2]) / denom
        px = o[0] + t * dx - c[0]
        py = o[1] + t * dy - c[1]
        pz = o[2] + t * dz - c[2]
        hit = (np.abs(denom) > 1e-9) & (t > _EPS) & (px * px + py * py + pz * pz <= r * r)
    t = np.where(hit, t, INF)
    flip = np.where(denom > 0, -1.0, 1.0)  # the face the ray sees
    return t, flip * n[0], flip * n[1], flip * n[2]


def panel(o, dx: Arr, dy: Arr, dz: Arr, p0, p1, z0: float, z1: float) -> Hit:
    """Thin vertical rectangle over the floor segment p0-p1, between heights z0 and z1 (both sides)."""
    ex, ey = p1[0] - p0[0], p1[1] - p0[1]
    length = float(np.hypot(ex, ey))
    ux, uy = ex / length, ey / length
    nx, ny = -uy, ux
    denom = dx * nx + dy * ny
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # parallel rays: inf/nan, then a miss
        t = ((p0[0] - o[0]) * nx + (p0[1] - o[1]) * ny) / denom
        s = (o[0] + t * dx - p0[0]) * ux + (o[1] + t * dy - p0[1]) * uy
        z = o[2] + t * dz
        hit = (np.abs(denom) > 1e-9) & (t > _EPS) & (s >= 0.0) & (s <= length) & (z >= z0) & (z <= z1)
    t = np.where(hit, t, INF)
    flip = np.where(denom > 0, -1.0, 1.0)
    return t, flip * nx, flip * ny, np.zeros_like(t)


def ray_2d_circle(x: float, y: float, ux: float, uy: float, cx: float, cy: float, r: float) -> float | None:
    """Distance along a unit floor-plane ray to a circle (None: miss or starting inside)."""
    ox, oy = x - cx, y - cy
    b = ox * ux + oy * uy
    c = ox * ox + oy * oy - r * r
    disc_ = b * b - c
    if disc_ < 0.0:
        return None
    t = -b - float(np.sqrt(disc_))
    if t < 0.0:
        return None if c > 0.0 else 0.0
    return t


def ray_2d_box(x: float, y: float, ux: float, uy: float, lo, hi) -> float | None:
    """Distance along a unit floor-plane ray to an axis-aligned rectangle (0 when starting inside)."""
    t_near, t_far = -np.inf, np.inf
    for p, u, a, b in ((x, ux, lo[0], hi[0]), (y, uy, lo[1], hi[1])):
        if abs(u) < 1e-12:
            if p < a or p > b:
                return None
            continue
        t1, t2 = (a - p) / u, (b - p) / u
        t_near = max(t_near, min(t1, t2))
        t_far = min(t_far, max(t1, t2))
    if t_near > t_far or t_far < 0.0:
        return None
    return max(0.0, t_near)
