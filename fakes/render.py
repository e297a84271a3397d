"""The simulated camera's picture: the world ray-cast through a pinhole camera, with ground truth.

Why ray casting in numpy rather than a rasteriser: the scene is a box room
plus a handful of analytic shapes, so one vectorised pass over precomputed
pixel rays draws the room, and each object is intersected only inside its
projected bounding box. A 320 x 240 frame takes a few milliseconds
(docs/readme/worlds.md lists measured figures). The pinhole model is
`core.types.Intrinsics.from_fov` (principal point at (W-1)/2, (H-1)/2),
the same one vision uses, so a target's projected centre here is where
vision should find it.

Depth is metres along the optical axis: pixel rays are built with an
optical-axis component of 1, so the ray parameter of the first hit is the
depth itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import cv2
import numpy as np

from core.types import Intrinsics
from fakes import shapes
from fakes.kinematics import wrap_angle
from fakes.world import CameraPose, SimTarget, World, _box_lohi, _panel_ends
from fakes.world_file import ObstacleSpec, OccluderSpec

_LIGHT = np.array([0.35, -0.25, 0.90]) / np.linalg.norm([0.35, -0.25, 0.90])  # from above, a little east
_NEAR = 0.01  # m
_CLIP = 1e-6  # m: the primitives hit only at depths past their epsilon (fakes.shapes), so nothing nearer is drawn
_PAIRS = {n: tuple(np.array(ij) for ij in zip(*[(i, j) for i in range(n) for j in range(i + 1, n)])) for n in (4, 8)}
_SKIN = (225, 185, 150)
_TROUSERS = (45, 45, 65)
_CLIFF = (15, 15, 15)
# Background materials (palette rows), then one row per object drawn this frame.
_FLOOR_A, _FLOOR_B, _CEILING, _WALL_W, _WALL_E, _WALL_S, _WALL_N, _CLIFF_ID, _N_BG = range(9)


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


@dataclass(frozen=True)
class Scene:
    """What one frame sees of the moving world, taken at the moment of capture.

    Taking it is cheap (a few copies of small values); drawing it is not.
    Keeping the two apart lets a camera capture at its own frame rate and
    draw only the frames somebody reads, with each drawn frame exactly what
    an immediate render would have given: the noise window is drawn from
    the world's noise generator at capture, in capture order, whether or
    not the frame is ever drawn.
    """

    time: float
    camera: CameraPose
    zoom: float
    body_theta: float
    targets: tuple[SimTarget, ...]
    obstacles: tuple[ObstacleSpec, ...]
    occluders: tuple[OccluderSpec, ...]
    light_gain: float
    noise_offset: int | None


# A camera effect takes the composited frame (float32 BGR, H x W x 3, linear 0..255 before noise and
# quantisation) and the scene it shows, and returns the frame (in place or new; the array it is given is
# reused for the next frame, so an effect that keeps state copies what it keeps). Effects run in order
# on every drawn frame, after compositing and before the sensor noise; see `Renderer.effects`.
CameraEffect = Callable[[np.ndarray, Scene], np.ndarray]


def _corners(kind: str, params) -> np.ndarray:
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


def _bgr(rgb) -> tuple[float, float, float]:
    return float(rgb[2]), float(rgb[1]), float(rgb[0])


class Renderer:
    """Draws `world` as seen by its camera; `zoom_ratio` is the focal-length multiplier at zoom 1."""

    def __init__(self, world: World, width: int, height: int, hfov: float, zoom_ratio: float = 4.0,
                 effects: Sequence[CameraEffect] = ()) -> None:
        if width < 2 or height < 2:
            raise ValueError(f"Renderer: image must be at least 2 x 2 pixels, got {width} x {height}")
        if not 0.0 < hfov < math.pi:
            raise ValueError(f"Renderer: hfov must be in (0, pi) rad, got {hfov}")
        self.world = world
        self.width, self.height = int(width), int(height)
        self.hfov = float(hfov)
        self.zoom_ratio = float(zoom_ratio)
        self.effects: list[CameraEffect] = list(effects)
        self._grid_cache: dict[float, tuple[np.ndarray, np.ndarray, Intrinsics]] = {}
        self._static = None  # (key, zbuf, ids, shade, palette) of the last static layer
        # wall shading by texture code (see _room): panel off, panel on, skirting board, floor/ceiling
        self._work: dict[tuple[int, int], dict[str, np.ndarray]] = {}
        self._shade_lut = np.zeros(256, np.float32)  # a 256-entry table, as cv2.LUT wants
        self._shade_lut[:4] = [1.0, np.float32(1.0) - np.float32(0.07), 0.75, 1.0]
        n = self.width * self.height * 3
        self._noise_extra = max(1024, n // 2)
        sigma = world.spec.camera_noise.sigma
        # A bank of noise drawn once; each frame uses a random window of it (cheap, still seeded).
        self._noise = (world.noise_rng.standard_normal(n + self._noise_extra, dtype=np.float32) * sigma
                       if sigma > 0 else None)

    @property
    def intrinsics(self) -> Intrinsics:
        return self.intrinsics_at(0.0)

    def intrinsics_at(self, zoom: float) -> Intrinsics:
        """Intrinsics at a zoom fraction 0..1 (focal length grows linearly to `zoom_ratio` times)."""
        return self._grid(zoom)[2]

    def _grid(self, zoom: float) -> tuple[np.ndarray, np.ndarray, Intrinsics]:
        z = round(min(max(float(zoom), 0.0), 1.0), 4)
        g = self._grid_cache.get(z)
        if g is None:
            base = Intrinsics.from_fov(self.width, self.height, self.hfov)
            k = 1.0 + z * (self.zoom_ratio - 1.0)
            intr = Intrinsics(base.width, base.height, base.fx * k, base.fy * k, base.cx, base.cy)
            a = ((np.arange(self.width) - intr.cx) / intr.fx).astype(np.float32)
            b = ((np.arange(self.height) - intr.cy) / intr.fy).astype(np.float32)
            g = (a, b, intr)
            if len(self._grid_cache) > 32:
                self._grid_cache.clear()
            self._grid_cache[z] = g
        return g

    # ------------------------------------------------------------ render
    def render(self, now: float) -> tuple[np.ndarray, np.ndarray, FrameTruth]:
        """(BGR uint8 H x W x 3, depth float32 H x W in m along the optical axis, FrameTruth) at `now` s."""
        return self.draw(self.capture(now))

    def capture(self, now: float) -> Scene:
        """The moving world as this frame sees it at `now` s (cheap); `draw` turns it into the picture."""
        w = self.world
        off = int(w.noise_rng.integers(0, self._noise_extra)) if self._noise is not None else None
        return Scene(now, w.camera_pose(), float(w.head.zoom), w.body.theta, tuple(replace(t) for t in w.targets),
                     tuple(w.active_obstacles()), tuple(w.active_occluders()), float(w.light_gain(now)), off)

    def draw(self, scene: Scene) -> tuple[np.ndarray, np.ndarray, FrameTruth]:
        """Ray-cast, composite, apply the camera effects, add sensor noise and quantise one captured scene.

        The static layer (room, obstacles, occluders, distractors) is reused while the camera and
        the set of objects stand still; only the targets are drawn into a copy of it every frame.
        """
        cam = scene.camera
        a, b, intr = self._grid(scene.zoom)
        cy_, sy_, cp, sp = math.cos(cam.yaw), math.sin(cam.yaw), math.cos(cam.pitch), math.sin(cam.pitch)
        fwd = (cp * cy_, cp * sy_, sp)
        right = (sy_, -cy_, 0.0)
        down = (sp * cy_, sp * sy_, -cp)
        B = self._buffers((self.height, self.width))
        dx, dy = B["dx"], B["dy"]  # a * right + b * down + fwd, summed in that order
        np.add((a * np.float32(right[0]))[None, :], (b * np.float32(down[0]))[:, None], out=dx)
        dx += np.float32(fwd[0])
        np.add((a * np.float32(right[1]))[None, :], (b * np.float32(down[1]))[:, None], out=dy)
        dy += np.float32(fwd[1])
        dz = B["dz"]  # one value per row, written out: the primitives' sub-boxes are then contiguous rows
        dz[:] = b[:, None] * np.float32(down[2]) + np.float32(fwd[2])
        o = (cam.x, cam.y, cam.z)

        zbuf, ids, shade, palette = self._static_layer(scene, o, (dx, dy, dz), (fwd, right, down), intr)
        target_ids: dict[int, tuple[int, int, int, int, int, int]] = {}  # target idx -> id, box, silhouette
        for obj in self._target_objects(scene):
            drawn = self._draw(obj, cam, o, (dx, dy, dz), (fwd, right, down), intr, zbuf, ids, shade, palette)
            if drawn is not None and obj[3] >= 0:
                target_ids[obj[3]] = drawn

        img = self._composite(palette, ids, np.multiply(shade, np.float32(scene.light_gain), out=B["gain"]), B)
        for effect in self.effects:
            img = effect(img, scene)
        if scene.noise_offset is not None:
            off = scene.noise_offset
            out = cv2.add(img, self._noise[off:off + img.size].reshape(img.shape), dtype=cv2.CV_8U)
        else:
            out = cv2.convertScaleAbs(img)  # img >= 0: rounds and saturates to uint8
        truth = self._truth(scene, fwd, right, down, intr, ids, target_ids)
        return out, zbuf, truth

    @staticmethod
    def _composite(palette, ids: np.ndarray, gain: np.ndarray, B: dict[str, np.ndarray]) -> np.ndarray:
        """palette[ids] * gain per pixel and channel (float32 BGR): one 256-entry table per channel.

        cv2.LUT gathers a channel several times faster than numpy's take of palette rows, and each
        product is the same float32 multiplication, so the frame is the same to the bit.
        """
        pal = np.asarray(palette, np.float32)
        if len(pal) > 256:  # more objects than a table holds: the general gather
            img = np.take(pal, ids, axis=0, out=B["img"])
            return cv2.multiply(img, cv2.merge([gain, gain, gain], B["gain3"]), dst=img)
        ids8 = B["ids8"]
        np.copyto(ids8, ids, casting="unsafe")  # ids < 256 here
        lut = B["lut"]
        chans = (B["ch0"], B["ch1"], B["ch2"])
        for c, ch in enumerate(chans):
            lut[:len(pal)] = pal[:, c]
            cv2.LUT(ids8, lut, dst=ch)
            cv2.multiply(ch, gain, dst=ch)
        return cv2.merge(chans, B["img"])

    def _static_layer(self, scene: Scene, o, rays, axes, intr):
        """Room plus obstacles, occluders and distractors: redrawn only when the camera or the set changes.

        A robot that waits (at an obstacle, for a target's start delay) then pays only for the targets.
        """
        w, cam = self.world, scene.camera
        key = (cam, round(float(scene.zoom), 4),
               tuple(i for i, ob in enumerate(w.spec.obstacles) if ob in scene.obstacles),
               tuple(i for i, oc in enumerate(w.spec.occluders) if oc in scene.occluders))
        if self._static is None or self._static[0] != key:
            palette = self._background_palette()
            zbuf, ids, shade = self._room(o, *rays)
            for obj in self._static_objects(scene):
                self._draw(obj, cam, o, rays, axes, intr, zbuf, ids, shade, palette)
            self._static = (key, zbuf, ids, shade, palette)
        _, zbuf, ids, shade, palette = self._static
        B = self._buffers(ids.shape)
        np.copyto(B["frame_ids"], ids)
        np.copyto(B["frame_shade"], shade)
        return zbuf.copy(), B["frame_ids"], B["frame_shade"], list(palette)

    def _draw(self, obj, cam, o, rays, axes, intr, zbuf, ids, shade, palette):
        """Z-buffer one primitive into the buffers inside its screen box; (id, box, silhouette pixels) or None."""
        kind, params, colour, _tidx, centre, radius = obj
        if kind in ("sphere", "disc"):
            box = self._screen_box(cam, *axes, intr, centre, radius)
            if box == (0, 0, self.width, self.height):  # near or reaching behind the camera: bound its cube
                box = self._hull_box(cam, *axes, intr, _corners(kind, params))
        else:
            box = self._hull_box(cam, *axes, intr, _corners(kind, params))
        if box is None:
            return None
        x0, y0, x1, y1 = box
        sub = (slice(y0, y1), slice(x0, x1))
        dx, dy, dz = rays
        t, nx, ny, nz = getattr(shapes, kind)(o, dx[sub], dy[sub], dz[sub], *params)
        hit = t < zbuf[sub]
        oid = len(palette)
        palette.append(_bgr(colour))
        silhouette = int(np.count_nonzero(np.isfinite(t)))
        if hit.any():
            amb = self.world.spec.lighting.ambient
            with np.errstate(invalid="ignore"):  # normals off the shape may be NaN; only hits are kept
                lam = amb + (1.0 - amb) * (0.5 + 0.5 * (nx * _LIGHT[0] + ny * _LIGHT[1] + nz * _LIGHT[2]))
            np.copyto(zbuf[sub], t, where=hit)  # in place, through the views
            np.copyto(ids[sub], np.int16(oid), where=hit)
            np.copyto(shade[sub], lam, where=hit, casting="same_kind")
        return oid, x0, y0, x1, y1, silhouette

    def _buffers(self, shape: tuple[int, int]) -> dict[str, np.ndarray]:
        """Work arrays for one image size, kept between frames.

        Why: a 320 x 240 float array is 300 KB, above the size the C allocator
        serves from its heap, so each temporary was mapped fresh from the kernel
        and its pages faulted in, which cost as much as the arithmetic itself.
        The room pass writes into these instead (`out=`).
        """
        buf = self._work.get(shape)
        if buf is None:
            f32 = ("ix", "iy", "tx", "ty", "tz", "dz2", "txy", "t", "hx", "hy", "hz", "tmp", "dx", "dy", "dz", "gain",
                   "frame_shade")
            buf = {k: np.empty(shape, np.float32) for k in f32}
            buf.update({k: np.empty(shape, np.int16) for k in ("wall_x", "walls", "flat")})
            buf.update({k: np.empty(shape, np.int32) for k in ("i1", "i2")})
            buf.update({k: np.empty(shape, bool) for k in ("on_z", "on_x", "b1")})
            buf.update({k: np.empty(shape, np.int8) for k in ("code", "c1")})
            buf["shade"] = np.empty(shape, np.float32)
            buf["frame_ids"] = np.empty(shape, np.int16)
            buf["img"] = np.empty(shape + (3,), np.float32)
            buf["gain3"] = np.empty(shape + (3,), np.float32)
            buf.update({k: np.empty(shape, np.float32) for k in ("ch0", "ch1", "ch2")})
            buf["ids8"] = np.empty(shape, np.uint8)
            buf["lut"] = np.zeros(256, np.float32)
            self._work = {shape: buf}
        return buf

    def _room(self, o, dx, dy, dz):
        """Exit point of each ray from the room box: floor (checker), walls (panelled), ceiling.

        Each surface has a fixed normal, so its shading is folded into its palette row
        (`_background_palette`); only the wall panel texture needs a per-pixel factor.

        Written for speed without changing a pixel: `dz` varies by row only, so its part is
        computed per row; selections are integer arithmetic on boolean masks and a lookup
        table instead of `np.where` and masked stores (several times slower in numpy); every
        array is a kept work buffer (`_buffers`); and every floating-point value is the same
        expression on the same operands as a plain numpy version would compute.
        The returned arrays are work buffers too: the static layer owns them until the next pass.
        """
        room = self.world.spec.room
        ox, oy, oz = o
        B = self._buffers(dx.shape)
        ix, iy, tx, ty, tz, tmp = B["ix"], B["iy"], B["tx"], B["ty"], B["tz"], B["tmp"]
        dz_row = np.ascontiguousarray(dz[:, :1])  # (H, 1): one value per row
        with np.errstate(divide="ignore", invalid="ignore"):
            np.divide(1.0, dx, out=ix)
            np.divide(1.0, dy, out=iy)
            iz = 1.0 / dz_row
            # tx = max(-ox / dx, (width - ox) / dx), each as a product with the reciprocal
            np.maximum(np.multiply(ix, -ox, out=tx), np.multiply(ix, room.width - ox, out=tmp), out=tx)
            np.maximum(np.multiply(iy, -oy, out=ty), np.multiply(iy, room.depth - oy, out=tmp), out=ty)
            tz[:] = np.maximum(-oz * iz, (room.wall_height - oz) * iz)
        dz2 = B["dz2"]
        dz2[:] = dz_row
        txy, t, hx, hy, hz = B["txy"], B["t"], B["hx"], B["hy"], B["hz"]
        np.minimum(tx, ty, out=txy)
        np.minimum(txy, tz, out=t)
        on_z = np.less_equal(tz, txy, out=B["on_z"])
        on_x = np.less_equal(tx, ty, out=B["on_x"])
        np.add(np.multiply(t, dx, out=hx), ox, out=hx)
        np.add(np.multiply(t, dy, out=hy), oy, out=hy)
        # Rows that show a wall and rows that show the floor or ceiling are two bands of the image
        # (a horizontal surface seen from inside a box is below or above its wall edges in every
        # column); the wall texture is worked out on the first band, the checker on the second.
        flat_rows = on_z.any(axis=1)
        wall_rows = ~on_z.all(axis=1)
        wr = np.flatnonzero(wall_rows)
        fr = np.flatnonzero(flat_rows)
        Wr = slice(int(wr[0]), int(wr[-1]) + 1) if wr.size else slice(0, 0)
        Fr = slice(int(fr[0]), int(fr[-1]) + 1) if fr.size else slice(0, 0)
        i16 = np.int16
        b1, i1, i2, tmp = B["b1"], B["i1"], B["i2"], B["tmp"]
        wall_x, walls, flat = B["wall_x"], B["walls"], B["flat"]
        ids = walls
        if wr.size:  # walls: west/east by the sign of dx, south/north by the sign of dy
            wx, w, b = wall_x[Wr], walls[Wr], b1[Wr]
            np.copyto(wx, np.greater(dx[Wr], 0, out=b))
            wx += _WALL_W
            np.copyto(w, np.greater(dy[Wr], 0, out=b))
            w += _WALL_S
            wx -= w
            wx *= on_x[Wr]
            w += wx
        if fr.size:  # floor (checker) or ceiling
            inv_tile = 1.0 / room.floor.tile
            f, j1, j2, tm = flat[Fr], i1[Fr], i2[Fr], tmp[Fr]
            # Hit points on the floor lie inside the room (x, y >= 0), so truncation is floor().
            np.copyto(j1, np.multiply(hx[Fr], inv_tile, out=tm), casting="unsafe")
            np.copyto(j2, np.multiply(hy[Fr], inv_tile, out=tm), casting="unsafe")
            j1 += j2
            j1 &= 1
            np.copyto(f, j1, casting="unsafe")
            f += i16(_FLOOR_A - _CEILING)
            f *= (dz_row[Fr] < 0).astype(i16)  # the ceiling where the row looks up
            f += i16(_CEILING)
        # each row: walls only, floor/ceiling only, or both mixed by on_z
        both = slice(max(Wr.start, Fr.start), min(Wr.stop, Fr.stop))
        for rows in (slice(0, Wr.start), slice(Wr.stop, self.height)):
            ids[rows] = flat[rows]  # no wall in these rows
        if both.start < both.stop:
            f = flat[both]
            f -= walls[both]
            f *= on_z[both]
            walls[both] += f
        for c in self.world.spec.cliffs:
            inside = on_z & (dz2 < 0) & (np.abs(hx - c.x) <= c.size[0] / 2) & (np.abs(hy - c.y) <= c.size[1] / 2)
            ids[inside] = _CLIFF_ID
        shade = B["shade"]
        if room.wall_texture:
            for rows in (slice(0, Wr.start), slice(Wr.stop, self.height)):
                shade[rows] = 1.0  # floor and ceiling only
            if wr.size:
                # code per pixel: 0/1 panel off/on, 2 skirting board, 3 floor or ceiling; shade from a table
                k = 1.0 / 0.6
                j1, j2, tm, b = i1[Wr], i2[Wr], tmp[Wr], b1[Wr]
                hz = np.add(np.multiply(t[Wr], dz2[Wr], out=B["hz"][Wr]), oz, out=B["hz"][Wr])
                np.copyto(j1, np.multiply(hy[Wr], k, out=tm), casting="unsafe")  # along y on the x-walls
                np.copyto(j2, np.multiply(hx[Wr], k, out=tm), casting="unsafe")  # along x on the y-walls
                j1 -= j2
                j1 *= on_x[Wr]
                j1 += j2
                np.copyto(j2, np.multiply(hz, 1.0 / 0.4, out=tm), casting="unsafe")
                j1 += j2
                j1 &= 1
                code, c1 = B["code"][Wr], B["c1"][Wr]
                np.copyto(code, j1, casting="unsafe")
                np.multiply(np.less(hz, 0.08, out=b).view(np.int8), np.int8(2), out=c1)
                np.maximum(code, c1, out=code)
                np.multiply(on_z[Wr].view(np.int8), np.int8(3), out=c1)
                np.maximum(code, c1, out=code)
                cv2.LUT(code.view(np.uint8), self._shade_lut, dst=shade[Wr])
        else:
            shade.fill(1.0)
        return t, ids, shade

    def _background_palette(self) -> list[tuple[float, float, float]]:
        """BGR rows for the room surfaces, each pre-shaded by its (inward) normal."""
        room = self.world.spec.room
        amb = self.world.spec.lighting.ambient

        def lit(rgb, n):
            k = amb + (1.0 - amb) * (0.5 + 0.5 * float(np.dot(n, _LIGHT)))
            return tuple(k * ch for ch in _bgr(rgb))

        floor_b = room.floor.colour_b if room.floor.texture == "checker" else room.floor.colour_a
        rows = [None] * _N_BG
        rows[_FLOOR_A] = lit(room.floor.colour_a, (0, 0, 1))
        rows[_FLOOR_B] = lit(floor_b, (0, 0, 1))
        rows[_CEILING] = lit(room.ceiling_colour, (0, 0, -1))
        rows[_WALL_W] = lit(room.wall_colour, (1, 0, 0))
        rows[_WALL_E] = lit(room.wall_colour, (-1, 0, 0))
        rows[_WALL_S] = lit(room.wall_colour, (0, 1, 0))
        rows[_WALL_N] = lit(room.wall_colour, (0, -1, 0))
        rows[_CLIFF_ID] = lit(_CLIFF, (0, 0, 1))
        return rows

    def _target_objects(self, scene: Scene):
        """(shape function, params, RGB colour, target index or -1, bounding centre, bounding radius)."""
        cam = scene.camera
        out = []
        for i, tg in enumerate(scene.targets):
            if not tg.visible:
                continue
            r = tg.size / 2.0
            if tg.shape == "ball":
                c = (tg.x, tg.y, tg.z)
                out.append(("sphere", (c, r), tg.colour, i, c, r))
            elif tg.shape == "disc":
                c = (tg.x, tg.y, tg.z)
                if tg.spec.yaw is None:
                    v = np.array([cam.x - c[0], cam.y - c[1], cam.z - c[2]])
                    n = tuple(v / max(np.linalg.norm(v), 1e-9))
                else:
                    n = (math.cos(tg.spec.yaw), math.sin(tg.spec.yaw), 0.0)
                out.append(("disc", (c, n, r), tg.colour, i, c, r))
            else:
                s = tg.spec.stature
                parts = [(0.0, 0.47 * s, 0.66 * r, _TROUSERS, -1), (0.47 * s, 0.82 * s, r, tg.colour, i),
                         (0.82 * s, 0.90 * s, 0.03 * s, _SKIN, -1)]
                for z0, z1, rr, col, idx in parts:
                    zc, half = (z0 + z1) / 2, (z1 - z0) / 2
                    out.append(("cylinder", (tg.x, tg.y, rr, z0, z1), col, idx, (tg.x, tg.y, zc),
                                math.hypot(rr, half)))
                hr = 0.065 * s
                hc = (tg.x, tg.y, s - hr)
                out.append(("sphere", (hc, hr), _SKIN, -1, hc, hr))
        return out

    def _static_objects(self, scene: Scene):
        """Obstacles, occluders and distractors present in the scene, in the same tuple form as `_target_objects`."""
        w = self.world
        out = []
        for ob in scene.obstacles:
            if ob.shape == "box":
                lo, hi = _box_lohi(ob)
                c = tuple((lo[k] + hi[k]) / 2 for k in range(3))
                out.append(("box", (lo, hi), ob.colour, -1, c, 0.5 * math.dist(lo, hi)))
            else:
                c = (ob.x, ob.y, ob.height / 2)
                out.append(("cylinder", (ob.x, ob.y, ob.radius, 0.0, ob.height), ob.colour, -1, c,
                            math.hypot(ob.radius, ob.height / 2)))
        for oc in scene.occluders:
            p0, p1 = _panel_ends(oc)
            c = (oc.x, oc.y, (oc.bottom + oc.height) / 2)
            out.append(("panel", (p0, p1, oc.bottom, oc.height), oc.colour, -1, c,
                        0.5 * math.hypot(oc.width, oc.height - oc.bottom)))
        room = w.spec.room
        for ds in w.spec.distractors:
            s = ds.size
            if ds.shape == "patch":
                z = 1.0 if ds.z is None else ds.z
                gaps = {"w": ds.x, "e": room.width - ds.x, "s": ds.y, "n": room.depth - ds.y}
                side = min(gaps, key=gaps.get)
                inset = 0.01
                if side in ("w", "e"):
                    xw = inset if side == "w" else room.width - inset
                    p0, p1 = (xw, ds.y - s / 2), (xw, ds.y + s / 2)
                    c = (xw, ds.y, z)
                else:
                    yw = inset if side == "s" else room.depth - inset
                    p0, p1 = (ds.x - s / 2, yw), (ds.x + s / 2, yw)
                    c = (ds.x, yw, z)
                out.append(("panel", (p0, p1, z - s / 2, z + s / 2), ds.colour, -1, c, s * 0.75))
            elif ds.shape == "ball":
                c = (ds.x, ds.y, s / 2 if ds.z is None else ds.z)
                out.append(("sphere", (c, s / 2), ds.colour, -1, c, s / 2))
            else:
                zc = s / 2 if ds.z is None else ds.z
                lo, hi = (ds.x - s / 2, ds.y - s / 2, zc - s / 2), (ds.x + s / 2, ds.y + s / 2, zc + s / 2)
                out.append(("box", (lo, hi), ds.colour, -1, (ds.x, ds.y, zc), s * 0.87))
        return out

    def _hull_box(self, cam, fwd, right, down, intr, corners: np.ndarray):
        """Pixel bounds [x0, x1) x [y0, y1) of the projection of a convex hull of `corners` (world, m), or None.

        Why: a bounding sphere's box is loose for a long panel or a tall cylinder, and when the sphere
        reaches behind the camera it can only say "the whole image", so an obstacle beside the robot
        cost a full-frame intersection. Here the hull is clipped at the depth below which nothing is
        drawn (every vertex in front, and each crossing of the clip plane on a segment between two
        vertices), which bounds every pixel the shape can hit.
        """
        v = corners - np.array((cam.x, cam.y, cam.z))
        cc = v @ np.array((right, down, fwd)).T  # camera frame: x right, y down, z along the optical axis
        z = cc[:, 2]
        front = z > _CLIP
        if not front.any():
            return None
        pts = cc[front]
        if not front.all():
            i, j = _PAIRS[len(corners)]
            zi, zj = z[i], z[j]
            cross = (zi - _CLIP) * (zj - _CLIP) < 0.0
            i, j = i[cross], j[cross]
            f = (_CLIP - z[i]) / (z[j] - z[i])
            cut = cc[i] + f[:, None] * (cc[j] - cc[i])
            cut[:, 2] = _CLIP
            pts = np.concatenate([pts, cut])
        u = intr.cx + intr.fx * pts[:, 0] / pts[:, 2]
        w = intr.cy + intr.fy * pts[:, 1] / pts[:, 2]
        u0, u1, v0, v1 = float(u.min()), float(u.max()), float(w.min()), float(w.max())
        if u1 < -2 or v1 < -2 or u0 > self.width + 1 or v0 > self.height + 1:
            return None
        x0, x1 = max(0, int(math.floor(u0)) - 1), min(self.width, int(math.ceil(u1)) + 2)
        y0, y1 = max(0, int(math.floor(v0)) - 1), min(self.height, int(math.ceil(v1)) + 2)
        if x0 >= x1 or y0 >= y1:
            return None
        return x0, y0, x1, y1

    def _screen_box(self, cam, fwd, right, down, intr, centre, radius):
        """Pixel bounds [x0, x1) x [y0, y1) that contain a sphere's projection (whole image if it is very near)."""
        v = (centre[0] - cam.x, centre[1] - cam.y, centre[2] - cam.z)
        zc = v[0] * fwd[0] + v[1] * fwd[1] + v[2] * fwd[2]
        if zc + radius <= _NEAR:
            return None  # wholly behind the camera
        if zc - radius <= _NEAR:
            return 0, 0, self.width, self.height
        xc = v[0] * right[0] + v[1] * right[1] + v[2] * right[2]
        yc = v[0] * down[0] + v[1] * down[1] + v[2] * down[2]
        near, far = zc - radius, zc + radius
        u0 = intr.cx + intr.fx * min((xc - radius) / near, (xc - radius) / far)
        u1 = intr.cx + intr.fx * max((xc + radius) / near, (xc + radius) / far)
        v0 = intr.cy + intr.fy * min((yc - radius) / near, (yc - radius) / far)
        v1 = intr.cy + intr.fy * max((yc + radius) / near, (yc + radius) / far)
        x0, x1 = max(0, int(math.floor(u0)) - 1), min(self.width, int(math.ceil(u1)) + 2)
        y0, y1 = max(0, int(math.floor(v0)) - 1), min(self.height, int(math.ceil(v1)) + 2)
        if x0 >= x1 or y0 >= y1:
            return None
        return x0, y0, x1, y1

    def _truth(self, scene: Scene, fwd, right, down, intr, ids, target_ids) -> FrameTruth:
        cam = scene.camera
        out = []
        for i, tg in enumerate(scene.targets):
            v = (tg.x - cam.x, tg.y - cam.y, tg.z - cam.z)
            zc = v[0] * fwd[0] + v[1] * fwd[1] + v[2] * fwd[2]
            centre = None
            if zc > _NEAR:
                xc = v[0] * right[0] + v[1] * right[1] + v[2] * right[2]
                yc = v[0] * down[0] + v[1] * down[1] + v[2] * down[2]
                centre = (intr.cx + intr.fx * xc / zc, intr.cy + intr.fy * yc / zc)
            box, frac, npx = None, 0.0, 0
            if i in target_ids:
                oid, x0, y0, x1, y1, sil = target_ids[i]
                mask = ids[y0:y1, x0:x1] == oid
                npx = int(np.count_nonzero(mask))
                if npx:
                    rows = np.flatnonzero(mask.any(axis=1))
                    cols = np.flatnonzero(mask.any(axis=0))
                    box = (x0 + int(cols[0]), y0 + int(rows[0]), int(cols[-1] - cols[0] + 1),
                           int(rows[-1] - rows[0] + 1))
                frac = npx / sil if sil else 0.0
            bearing = wrap_angle(math.atan2(v[1], v[0]) - scene.body_theta)
            out.append(TargetPixels(tg.name, box, centre, math.sqrt(v[0] ** 2 + v[1] ** 2 + v[2] ** 2), bearing,
                                    wrap_angle(math.atan2(v[1], v[0]) - cam.yaw), frac, npx, tg.speed, tg.x, tg.y))
        return FrameTruth(scene.time, cam, tuple(out))
