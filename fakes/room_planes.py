"""The room box drawn as six textured planes: one `cv2.warpPerspective` per visible face and frame.

Why (issue 12 point 4): the room is static and its faces are planes, so each
face's picture is a homography of a texture drawn once per world: its paint
lit by the face's normal (`room_surfaces.background_palette`), the floor's
checker and cliffs, the walls' panels and skirting board, and the photo-like
grain (`fakes.textures`). A frame then costs one warp per face the camera
sees (in C, over the face's screen box) instead of a ray per pixel in numpy:
about a fifth of the time. Each face's pixels are those inside its outline,
clipped in 3-D to the camera's front and to the frame, and filled as a polygon,
so a face is never drawn where only the backward extension of a ray meets it.

Textures are in texels of 1 / `FLOOR_TEXELS_PER_M` m on the floor (the robot
looks at it from close by) and 1 / `WALL_TEXELS_PER_M` m elsewhere, sampled
bilinearly; stored as uint8 BGR at unit light (the camera's exposure, white
balance, light level and vignetting scale them afterwards, in float).
Depth is the exact exit distance of each ray from the box (`exit_depth`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from core.types import Intrinsics
from fakes.room_surfaces import (CEILING, CLIFF_ID, FLOOR_A, FLOOR_B, SHADE_LUT, WALL_E, WALL_N, WALL_S, WALL_W,
                                 _padded, _wrap, background_palette)
from fakes.textures import TEXELS, TILE_M

FLOOR_TEXELS_PER_M = 128.0  # 7.8 mm, as the walls: a larger texture costs more in cache misses than it adds
WALL_TEXELS_PER_M = 128.0  # 7.8 mm: the grain's own texel (TILE_M / TEXELS)
_NEAR = 1e-3  # m in front of the camera: outlines are clipped there before projection
_CACHE: dict[str, tuple["Face", ...]] = {}


@dataclass(frozen=True)
class Face:
    """One face of the room: points origin + s u + t v (s in [0, size[0]], t in [0, size[1]] m), its inward
    normal, and its texture (rows along v, columns along u, `k` texels per m, texel centres at (i + 0.5) / k)."""

    name: str
    origin: tuple[float, float, float]
    u: tuple[float, float, float]
    v: tuple[float, float, float]
    normal: tuple[float, float, float]
    size: tuple[float, float]
    k: float
    texture: np.ndarray


def room_faces(spec, seed: int) -> tuple[Face, ...]:
    """The six textured faces of `spec`'s room for the world `seed` (the grain's): built once, cached.

    The key is everything the textures depend on (room, ambient light, cliffs, seed), so worlds that
    share a room share its textures.
    """
    key = repr((spec.room, spec.lighting.ambient, spec.cliffs, int(seed)))
    faces = _CACHE.get(key)
    if faces is None:
        faces = _build(spec, int(seed))
        if len(_CACHE) >= 4:
            _CACHE.clear()
        _CACHE[key] = faces
    return faces


def _build(spec, seed: int) -> tuple[Face, ...]:
    room = spec.room
    W, D, Hh = room.width, room.depth, room.wall_height
    pal = np.asarray(background_palette(spec), np.float32)
    x_, y_, z_ = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
    layout = [  # name, palette row, origin, u, v, inward normal, size, texels per m
        ("floor", FLOOR_A, (0.0, 0.0, 0.0), x_, y_, (0.0, 0.0, 1.0), (W, D), FLOOR_TEXELS_PER_M),
        ("ceiling", CEILING, (0.0, 0.0, Hh), x_, y_, (0.0, 0.0, -1.0), (W, D), WALL_TEXELS_PER_M),
        ("west", WALL_W, (0.0, 0.0, 0.0), y_, z_, (1.0, 0.0, 0.0), (D, Hh), WALL_TEXELS_PER_M),
        ("east", WALL_E, (W, 0.0, 0.0), y_, z_, (-1.0, 0.0, 0.0), (D, Hh), WALL_TEXELS_PER_M),
        ("south", WALL_S, (0.0, 0.0, 0.0), x_, z_, (0.0, 1.0, 0.0), (W, Hh), WALL_TEXELS_PER_M),
        ("north", WALL_N, (0.0, D, 0.0), x_, z_, (0.0, -1.0, 0.0), (W, Hh), WALL_TEXELS_PER_M),
    ]
    out = []
    for name, row, origin, u, v, n, size, k in layout:
        cols, rows = max(1, int(math.ceil(size[0] * k))), max(1, int(math.ceil(size[1] * k)))
        s = ((np.arange(cols, dtype=np.float32) + 0.5) / np.float32(k))[None, :].repeat(rows, 0)
        t = ((np.arange(rows, dtype=np.float32) + 0.5) / np.float32(k))[:, None].repeat(cols, 1)
        if name in ("floor", "ceiling"):
            hx, hy, hz = s, t, np.full_like(s, origin[2])
        elif name in ("west", "east"):
            hx, hy, hz = np.full_like(s, origin[0]), s, t
        else:
            hx, hy, hz = s, np.full_like(s, origin[1]), t
        ids = np.full(s.shape, row, np.int16)
        shade = np.ones(s.shape, np.float32)
        if name == "floor":
            # the checker: which tile, as the ray renderer drew it (x, y >= 0 in the room: truncation is floor)
            parity = ((hx / np.float32(room.floor.tile)).astype(np.int32)
                      + (hy / np.float32(room.floor.tile)).astype(np.int32)) & 1
            ids = np.where(parity == 1, FLOOR_B, FLOOR_A).astype(np.int16)
            for c in spec.cliffs:
                inside = (np.abs(hx - c.x) <= c.size[0] / 2) & (np.abs(hy - c.y) <= c.size[1] / 2)
                ids[inside] = CLIFF_ID
        elif name != "ceiling" and room.wall_texture:
            # panels 0.6 m wide and 0.4 m high in alternate shades, a skirting board below 0.08 m
            code = ((s * np.float32(1.0 / 0.6)).astype(np.int32) + (hz * np.float32(1.0 / 0.4)).astype(np.int32)) & 1
            code = np.maximum(code, 2 * (hz < 0.08))
            shade = SHADE_LUT[code]
        if room.floor.grain > 0 or room.wall_grain > 0:
            # grain coordinates: (x, y) on the floor and ceiling, (along the wall, height shifted) on a wall
            kk = np.float32(TEXELS / TILE_M)
            if name in ("floor", "ceiling"):
                gu, gv = hx * kk, hy * kk
            else:
                gu, gv = s * kk, (hz + np.float32(0.37 * TILE_M)) * kk
            tex = cv2.remap(_padded(seed), _wrap(gu), _wrap(gv), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            strength = room.floor.grain if name == "floor" else room.wall_grain
            shade = shade * np.maximum(np.float32(1.0) + np.float32(strength) * tex, np.float32(0.05))
        colour = pal[ids] * shade[:, :, None]
        texture = np.clip(np.rint(colour), 0, 255).astype(np.uint8)
        texture.flags.writeable = False
        out.append(Face(name, origin, u, v, n, size, float(k), texture))
    return tuple(out)


def _camera_matrix(fwd, right, down, intr: Intrinsics) -> np.ndarray:
    """M with ray = M @ (u, v, 1): the pixel's ray (optical-axis component 1) in world axes."""
    axes = np.array([right, down, fwd], np.float64).T  # columns
    kinv = np.array([[1.0 / intr.fx, 0.0, -intr.cx / intr.fx], [0.0, 1.0 / intr.fy, -intr.cy / intr.fy],
                     [0.0, 0.0, 1.0]])
    return axes @ kinv


def _row(M: np.ndarray, axis) -> np.ndarray:
    """axis . M for an axis-aligned unit vector."""
    k = 0 if axis[0] else (1 if axis[1] else 2)
    return M[k] * float(axis[k])


def _clip(poly: list[tuple[float, float, float]], planes) -> list[tuple[float, float, float]]:
    """Sutherland-Hodgman: the part of a convex polygon (camera-frame points) where every plane
    a x + b y + c z + d >= 0. Plain floats: a handful of points, where numpy's per-call cost would dominate."""
    for a, b, c, d in planes:
        if not poly:
            break
        out = []
        n = len(poly)
        for i in range(n):
            p, q = poly[i], poly[(i + 1) % n]
            fp = a * p[0] + b * p[1] + c * p[2] + d
            fq = a * q[0] + b * q[1] + c * q[2] + d
            if fp >= 0:
                out.append(p)
            if (fp >= 0) != (fq >= 0):
                k = fp / (fp - fq)
                out.append((p[0] + (q[0] - p[0]) * k, p[1] + (q[1] - p[1]) * k, p[2] + (q[2] - p[2]) * k))
        poly = out
    return poly


def _inside(us: list[float], vs: list[float], x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    """Pixel centres of the box [x0, x1) x [y0, y1) inside the convex polygon (us, vs), edges included.

    Exact half-planes per row rather than `cv2.fillPoly`, which rounds vertices to whole rows and so
    misplaces a shallow edge by a pixel or two. A hair (1e-6 px) of slack: a centre on the edge between
    two faces belongs to both (the later one wins), never to neither.
    """
    n = len(us)
    area = 0.0
    for i in range(n):
        area += us[i] * vs[(i + 1) % n] - us[(i + 1) % n] * vs[i]
    sign = 1.0 if area >= 0 else -1.0
    rows = np.arange(y0, y1, dtype=np.float64)
    lo, hi = np.full(rows.shape, -np.inf), np.full(rows.shape, np.inf)
    # per edge, in plain floats (a polygon has a handful): inside is A u + B v + C >= 0; the bound on u
    # is an array over the rows only, so numpy's per-call cost is paid per edge, not per pixel
    for i in range(n):
        u, v, un, vn = us[i], vs[i], us[(i + 1) % n], vs[(i + 1) % n]
        A, B = -sign * (vn - v), sign * (un - u)
        C = -(A * u + B * v) + 1e-6 * math.hypot(A, B)
        if A > 0:
            np.maximum(lo, (B * rows + C) * (-1.0 / A), out=lo)
        elif A < 0:
            np.minimum(hi, (B * rows + C) * (-1.0 / A), out=hi)
        else:  # a horizontal edge: rows on its outer side are empty
            hi[B * rows + C < 0] = -np.inf
    cols = np.arange(x0, x1, dtype=np.float64)
    return (cols >= lo[:, None]) & (cols <= hi[:, None])


def draw_room(faces: tuple[Face, ...], o, fwd, right, down, intr: Intrinsics, img: np.ndarray,
              tmp: np.ndarray, face_ids: np.ndarray | None = None) -> None:
    """Draw the room into `img` (uint8 BGR, unit light): each face's texture warped onto its outline.

    `tmp` (like `img`) is a work buffer; `face_ids` (uint8, H x W), if given, gets each pixel's face
    (its index in `faces`), 255 where none was drawn.
    """
    h, w = img.shape[:2]
    fx, fy, cx, cy = intr.fx, intr.fy, intr.cx, intr.cy
    m = 1.0  # px beyond the frame: the outline is clipped there, so every pixel centre is covered
    planes = ((0.0, 0.0, 1.0, -_NEAR), (fx, 0.0, cx + 1 + m, 0.0), (-fx, 0.0, (w + m) - cx, 0.0),
              (0.0, fy, cy + 1 + m, 0.0), (0.0, -fy, (h + m) - cy, 0.0))
    ox, oy, oz = o

    def cam(p):
        vx, vy, vz = p[0] - ox, p[1] - oy, p[2] - oz
        return (vx * right[0] + vy * right[1] + vz * right[2], vx * down[0] + vy * down[1] + vz * down[2],
                vx * fwd[0] + vy * fwd[1] + vz * fwd[2])

    if face_ids is not None:
        face_ids.fill(255)
    drawn = []
    for i, f in enumerate(faces):
        (x, y, z), (ux, uy, uz), (vx, vy, vz), (su, sv) = f.origin, f.u, f.v, f.size
        corners = [(x, y, z), (x + su * ux, y + su * uy, z + su * uz),
                   (x + su * ux + sv * vx, y + su * uy + sv * vy, z + su * uz + sv * vz),
                   (x + sv * vx, y + sv * vy, z + sv * vz)]
        poly = _clip([cam(p) for p in corners], planes)
        if len(poly) < 3:
            continue
        us = [cx + fx * p[0] / p[2] for p in poly]
        vs = [cy + fy * p[1] / p[2] for p in poly]
        x0, y0 = max(0, int(math.floor(min(us)))), max(0, int(math.floor(min(vs))))
        x1, y1 = min(w, int(math.ceil(max(us))) + 1), min(h, int(math.ceil(max(vs))) + 1)
        if x1 <= x0 or y1 <= y0:
            continue
        drawn.append(((x1 - x0) * (y1 - y0), i, f, (x0, y0, x1, y1), us, vs))
    # The faces tile the frame, so the one with the largest box is drawn over all of its box unmasked:
    # whatever it covers that is not its own belongs to a face drawn (masked) after it.
    drawn.sort(key=lambda d: -d[0])
    o = np.asarray(o, np.float64)
    M = _camera_matrix(fwd, right, down, intr)
    for j, (_, i, f, (x0, y0, x1, y1), us, vs) in enumerate(drawn):
        n, U, V, org = f.normal, f.u, f.v, f.origin
        # the faces are axis-aligned: a . (M p) for a unit axis a is that row of M, signed
        den = _row(M, n)  # n . ray
        rel = (o[0] - org[0], o[1] - org[1], o[2] - org[2])
        dist = -(n[0] * rel[0] + n[1] * rel[1] + n[2] * rel[2])
        s_row = (U[0] * rel[0] + U[1] * rel[1] + U[2] * rel[2]) * den + dist * _row(M, U)  # s * (n . ray)
        t_row = (V[0] * rel[0] + V[1] * rel[1] + V[2] * rel[2]) * den + dist * _row(M, V)
        H = np.array([f.k * s_row - 0.5 * den, f.k * t_row - 0.5 * den, den])
        H[:, 2] += H[:, 0] * x0 + H[:, 1] * y0  # the box's own pixel origin
        sub = (slice(y0, y1), slice(x0, x1))
        flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
        if j == 0:
            cv2.warpPerspective(f.texture, H, (x1 - x0, y1 - y0), dst=img[sub], flags=flags,
                                borderMode=cv2.BORDER_REPLICATE)
            if face_ids is not None:
                face_ids[sub] = i
            continue
        mask = _inside(us, vs, x0, y0, x1, y1)
        t = tmp[sub]
        cv2.warpPerspective(f.texture, H, (x1 - x0, y1 - y0), dst=t, flags=flags, borderMode=cv2.BORDER_REPLICATE)
        cv2.copyTo(t, mask.view(np.uint8), img[sub])
        if face_ids is not None:
            np.copyto(face_ids[sub], np.uint8(i), where=mask)


def exit_depth(room, o, dx: np.ndarray, dy: np.ndarray, dz: np.ndarray) -> np.ndarray:
    """Depth (the ray parameter, rays with optical-axis component 1) where each ray leaves the room box."""
    ox, oy, oz = o
    with np.errstate(divide="ignore", invalid="ignore"):
        ix, iy, iz = 1.0 / dx, 1.0 / dy, 1.0 / dz
        tx = np.maximum(ix * np.float32(-ox), ix * np.float32(room.width - ox))
        ty = np.maximum(iy * np.float32(-oy), iy * np.float32(room.depth - oy))
        tz = np.maximum(iz * np.float32(-oz), iz * np.float32(room.wall_height - oz))
    return np.minimum(np.minimum(tx, ty), tz).astype(np.float32, copy=False)
