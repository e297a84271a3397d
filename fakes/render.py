"""The simulated camera's picture: the room's faces as textured planes, the objects ray-cast, with ground truth.

Why this split: the room is a box whose faces are planes, so each face's
picture is one homography of a texture drawn once per world
(`fakes.room_planes`, one `cv2.warpPerspective` per visible face); the
objects are a handful of analytic shapes, each intersected by numpy pixel
rays only inside its projected bounding box. A 320 x 240 frame takes a few
milliseconds (docs/readme/performance.md lists measured figures). The
pinhole model is `core.types.Intrinsics.from_fov` (principal point at
(W-1)/2, (H-1)/2), the same one vision uses, so a target's projected centre
here is where vision should find it.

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
from fakes.camera_model import CameraModel
from fakes.kinematics import wrap_angle
from fakes.world import CameraPose, SimTarget, World
from fakes.world_file import ObstacleSpec, OccluderSpec

from fakes.frame_truth import FrameTruth, TargetPixels, frame_truth
from fakes.room_planes import draw_room, exit_depth, room_faces
from fakes.room_surfaces import LIGHT, bgr
from fakes.scene_objects import static_objects, target_objects
from fakes.screen_bounds import corners, hull_box, screen_box

__all__ = ["CameraEffect", "FrameTruth", "Renderer", "Scene", "TargetPixels"]

_SHININESS = 40.0  # Blinn-Phong exponent of a ball's highlight: a small, bright spot like a plastic ball's
# the light's direction as Python floats: a numpy float64 scalar would make every product with a float32
# ray array float64 (NumPy 2's promotion), twice the memory work for nothing
_LX, _LY, _LZ = (float(v) for v in LIGHT)


def project(cam: CameraPose, intr: Intrinsics, p: tuple[float, float, float]) -> tuple[float, float] | None:
    """Pinhole pixel (u, v) of world point `p` seen from `cam`, None behind the camera."""
    cy_, sy_, cp, sp = math.cos(cam.yaw), math.sin(cam.yaw), math.cos(cam.pitch), math.sin(cam.pitch)
    v = (p[0] - cam.x, p[1] - cam.y, p[2] - cam.z)
    zc = v[0] * cp * cy_ + v[1] * cp * sy_ + v[2] * sp
    if zc <= 1e-3:
        return None
    xc = v[0] * sy_ - v[1] * cy_
    yc = v[0] * sp * cy_ + v[1] * sp * sy_ - v[2] * cp
    return intr.cx + intr.fx * xc / zc, intr.cy + intr.fy * yc / zc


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
    # the camera's own motion over the last frame interval: (vx, vy, vz) m/s and (yaw, pitch) rates rad/s
    camera_motion: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)


# A camera effect takes the frame (float32 BGR, H x W x 3, 0..255, exposed, blurred and distorted by the
# camera model, before noise and quantisation) and the scene it shows, and returns the frame (in place or
# new; the array it is given is reused for the next frame, so an effect that keeps state copies what it
# keeps). Effects run in order on every drawn frame, before the sensor noise; see `Renderer.effects`.
CameraEffect = Callable[[np.ndarray, Scene], np.ndarray]


class _Rays:
    """The pixel rays of one frame (optical-axis component 1), worked out only in the boxes asked for.

    Why: the room needs none (its faces are warped), so only the objects' screen boxes are paid for;
    each ray is the same float32 sum (a * right + b * down + fwd, in that order) whatever box it is in.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, fwd, right, down) -> None:
        self.a, self.b, self.fwd, self.right, self.down = a, b, fwd, right, down

    def at(self, sub: tuple[slice, slice]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b = self.a[sub[1]], self.b[sub[0]]
        f32 = np.float32
        out = []
        for k in range(3):
            d = np.add((a * f32(self.right[k]))[None, :], (b * f32(self.down[k]))[:, None])
            d += f32(self.fwd[k])
            out.append(d)
        return out[0], out[1], out[2]


class Renderer:
    """Draws `world` as seen by its camera; `zoom_ratio` is the focal-length multiplier at zoom 1.

    `depth=False` says nobody reads the depth image: it is then returned as drawn (ideal pinhole
    pixels), not put through the lens like the colour image, which saves a remap per frame.
    """

    def __init__(self, world: World, width: int, height: int, hfov: float, zoom_ratio: float = 4.0,
                 effects: Sequence[CameraEffect] = (), depth: bool = True) -> None:
        if width < 2 or height < 2:
            raise ValueError(f"Renderer: image must be at least 2 x 2 pixels, got {width} x {height}")
        if not 0.0 < hfov < math.pi:
            raise ValueError(f"Renderer: hfov must be in (0, pi) rad, got {hfov}")
        self.world = world
        self.width, self.height = int(width), int(height)
        self.hfov = float(hfov)
        self.zoom_ratio = float(zoom_ratio)
        self.effects: list[CameraEffect] = list(effects)
        self.depth = bool(depth)
        self._grid_cache: dict[float, tuple[np.ndarray, np.ndarray, Intrinsics]] = {}
        self._static = None  # (key, colours) of the static layer kept in the static buffers
        self._last_static_key = None  # the key of the last static layer drawn
        self._work: dict[tuple[int, int], dict[str, np.ndarray]] = {}
        self.camera = CameraModel(world.spec, self.width, self.height, world.noise_rng)
        vig = self.camera.vignette
        self._vignette8 = None if vig is None else np.ascontiguousarray(np.repeat(
            np.clip(np.rint(vig * 255.0), 0, 255).astype(np.uint8)[:, :, None], 3, axis=2))
        self._prev_capture: tuple[float, CameraPose] | None = None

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
        cm = self.camera
        off = int(w.noise_rng.integers(0, cm.noise_extra)) if cm.noise_bank is not None else None
        pose = w.camera_pose()
        motion = (0.0, 0.0, 0.0, 0.0, 0.0)
        prev = self._prev_capture
        if prev is not None and now > prev[0]:
            dt, p = now - prev[0], prev[1]
            motion = ((pose.x - p.x) / dt, (pose.y - p.y) / dt, (pose.z - p.z) / dt,
                      wrap_angle(pose.yaw - p.yaw) / dt, (pose.pitch - p.pitch) / dt)
        self._prev_capture = (now, pose)
        return Scene(now, pose, float(w.head.zoom), w.body.theta, tuple(replace(t) for t in w.targets),
                     tuple(w.active_obstacles()), tuple(w.active_occluders()), float(w.light_gain(now)), off, motion)

    def draw(self, scene: Scene) -> tuple[np.ndarray, np.ndarray, FrameTruth]:
        """Draw one captured scene, then put it through the camera (`fakes.camera_model`).

        The static layer (room, obstacles, occluders, distractors; bytes at unit light) is reused while
        the camera and the set of objects stand still; only the targets are drawn into a copy of it
        every frame. Camera order: exposure, white balance and the light (a gain per channel), the
        vignetting, specular highlights, metering for the next frame's exposure, motion blur and
        defocus, lens distortion, the `effects` (on a float32 copy), sensor noise and quantisation, JPEG.
        From the exposure on, the frame is bytes: a quarter of the memory a float frame moves.
        """
        cam = scene.camera
        a, b, intr = self._grid(scene.zoom)
        cy_, sy_, cp, sp = math.cos(cam.yaw), math.sin(cam.yaw), math.cos(cam.pitch), math.sin(cam.pitch)
        fwd = (cp * cy_, cp * sy_, sp)
        right = (sy_, -cy_, 0.0)
        down = (sp * cy_, sp * sy_, -cp)
        B = self._buffers((self.height, self.width))
        rays = _Rays(a, b, fwd, right, down)
        o = (cam.x, cam.y, cam.z)

        img8, zbuf, ids, colours = self._static_layer(scene, o, rays, (fwd, right, down), intr)
        target_ids: dict[int, tuple[int, int, int, int, int, int]] = {}  # target idx -> id, box, silhouette
        highlights: list[tuple[tuple[slice, slice], int, np.ndarray]] = []
        for obj in target_objects(scene):
            gloss = scene.targets[obj[3]].spec.gloss if obj[3] >= 0 and obj[0] == "sphere" else 0.0
            drawn = self._draw(obj, cam, o, rays, (fwd, right, down), intr, zbuf, ids, img8, colours,
                               gloss, highlights)
            if drawn is not None and obj[3] >= 0:
                target_ids[obj[3]] = drawn

        cm = self.camera
        t_exp, _gain = cm.exposure_split()
        sigma_table = cm.sigma_table() if cm.noise_bank is not None else None
        light = np.float32(scene.light_gain)
        gains = cm.channel_gains() * float(light)  # BGR: light level and colour, exposure, white balance
        # exposure as a gain per channel (each level times its gain, rounded and saturated: `cv2.transform`
        # by the diagonal matrix, a third of the time a table per channel took), then the vignetting (a
        # byte map scaled by 1/255): on bytes, a quarter of the memory a float frame moves
        frame = cv2.transform(img8, np.diag(gains), dst=B["frame8"])
        if self._vignette8 is not None:
            cv2.multiply(frame, self._vignette8, dst=frame, scale=1.0 / 255.0)
        for sub, oid, spec_ in highlights:  # white light off a glossy ball, after any nearer object is drawn
            keep = ids[sub] == oid
            if keep.any():
                vig = cm.vignette[sub] if cm.vignette is not None else np.float32(1.0)
                lift = (spec_ * keep * vig * light * np.float32(255.0))[:, :, None] * (gains / float(light)).astype(
                    np.float32)
                frame[sub] = cv2.add(frame[sub], lift, dtype=cv2.CV_8U)
        cm.meter(frame, scene.time)
        frame = self._blur(frame, scene, cam, intr, t_exp, ids, target_ids)
        if cm.lens.active:
            frame = cm.distort_image(frame, intr)
            if self.depth:
                zbuf = cm.distort_image(zbuf, intr, cv2.INTER_NEAREST)
        if self.effects:  # the effects' contract: a float32 frame
            fimg = frame.astype(np.float32)
            for effect in self.effects:
                fimg = effect(fimg, scene)
            frame = fimg
        out = cm.quantise(frame, scene.noise_offset if sigma_table is not None else None, sigma_table)
        distort = (lambda u, v: cm.lens.distort(u, v, intr)) if cm.lens.active else None
        truth = frame_truth(scene, fwd, right, down, intr, ids, target_ids, distort,
                            distort is not None and cm.lens.monotone(intr))
        return out, zbuf, truth

    def _blur(self, img: np.ndarray, scene: Scene, cam: CameraPose, intr: Intrinsics, t_exp: float,
              ids: np.ndarray, target_ids: dict) -> np.ndarray:
        """Motion blur and defocus: the whole frame by the camera's turn, each target by its own image motion."""
        cm = self.camera
        vx, vy, vz, w_yaw, w_pitch = scene.camera_motion
        du, dv = intr.fx * w_yaw * t_exp, intr.fy * w_pitch * t_exp
        kb = cm.blur_kernels(du, dv)
        out = img if kb is None else cv2.sepFilter2D(img, -1, kb[0], kb[1], borderType=cv2.BORDER_REFLECT)
        if not cm.spec.motion_blur or not target_ids:
            return out
        then = CameraPose(cam.x - vx * t_exp, cam.y - vy * t_exp, cam.z - vz * t_exp, cam.yaw - w_yaw * t_exp,
                          cam.pitch - w_pitch * t_exp)
        for idx, (oid, x0, y0, x1, y1, _sil) in target_ids.items():
            tg = scene.targets[idx]
            vtx, vty = tg.speed * math.cos(tg.heading), tg.speed * math.sin(tg.heading)
            p1 = project(cam, intr, (tg.x, tg.y, tg.z))
            p0 = project(then, intr, (tg.x - vtx * t_exp, tg.y - vty * t_exp, tg.z))
            if p0 is None or p1 is None:
                continue
            tu, tv = p1[0] - p0[0], p1[1] - p0[1]
            if abs(abs(tu) - abs(du)) < 0.5 and abs(abs(tv) - abs(dv)) < 0.5:
                continue  # the frame's own blur is the target's
            kt = cm.blur_kernels(tu, tv)
            if kt is None:
                continue
            px, py = len(kt[0]) // 2 + 1, len(kt[1]) // 2 + 1
            X0, Y0 = max(0, x0 - px), max(0, y0 - py)
            X1, Y1 = min(self.width, x1 + px), min(self.height, y1 + py)
            if out is img:
                out = img.copy()
            sub = (slice(Y0, Y1), slice(X0, X1))
            mask = (ids[sub] == oid).astype(np.float32)
            if not mask.any():
                continue
            fg = cv2.sepFilter2D(img[sub].astype(np.float32) * mask[:, :, None], -1, kt[0], kt[1],
                                 borderType=cv2.BORDER_REPLICATE)
            alpha = cv2.sepFilter2D(mask, -1, kt[0], kt[1], borderType=cv2.BORDER_REPLICATE)
            out[sub] = cv2.convertScaleAbs(fg + (1.0 - alpha)[:, :, None] * out[sub])
        return out

    def _static_layer(self, scene: Scene, o, rays, axes, intr):
        """Room plus obstacles, occluders and distractors: redrawn only when the camera or the set changes.

        A robot that waits (at an obstacle, for a target's start delay) then pays only for the targets.
        The layer is drawn straight into this frame's buffers; a clean copy of it is kept only once the
        same layer comes twice in a row (the camera stood still), since a moving camera, the usual case,
        never reuses it: copying it aside on every frame cost three frame-sized copies for nothing.
        """
        w, cam = self.world, scene.camera
        key = (cam, round(float(scene.zoom), 4),
               tuple(i for i, ob in enumerate(w.spec.obstacles) if ob in scene.obstacles),
               tuple(i for i, oc in enumerate(w.spec.occluders) if oc in scene.occluders))
        B = self._buffers((self.height, self.width))
        img8, ids = B["frame_img8"], B["frame_ids"]
        if self._static is not None and self._static[0] == key:
            np.copyto(img8, B["static8"])
            np.copyto(ids, B["static_ids"])
            return img8, B["static_z"].copy(), ids, list(self._static[1])
        fwd, right, down = axes
        draw_room(room_faces(w.spec, w.seed), o, fwd, right, down, intr, img8, B["tmp8"])
        ids.fill(0)
        if self.depth:
            zbuf = exit_depth(w.spec.room, o, *rays.at((slice(None), slice(None))))
        else:  # nobody reads it: the room's depth is worked out only where an object is drawn (`_draw`)
            zbuf = np.full((self.height, self.width), np.inf, np.float32)
        colours: list[tuple[float, float, float]] = []
        for obj in static_objects(scene, w.spec):
            self._draw(obj, cam, o, rays, axes, intr, zbuf, ids, img8, colours)
        if key == self._last_static_key:  # the same layer twice in a row: keep it for the frames to come
            np.copyto(B["static8"], img8)
            np.copyto(B["static_ids"], ids)
            np.copyto(B["static_z"], zbuf)
            self._static = (key, tuple(colours))
        self._last_static_key = key
        return img8, zbuf, ids, colours

    def _draw(self, obj, cam, o, rays, axes, intr, zbuf, ids, img8, colours, gloss: float = 0.0,
              highlights: list | None = None):
        """Z-buffer one primitive into the buffers inside its screen box; (id, box, silhouette pixels) or None.

        Its pixels get its colour (BGR, appended to `colours`; its id is the row number from 1, 0 is the
        room) times its Lambert shade, rounded into `img8`.

        A glossy primitive (`gloss` > 0) also appends (sub-box, id, specular term) to `highlights`:
        Blinn-Phong, the half-vector between the light and the view direction (exponent `_SHININESS`).
        """
        kind, params, colour, _tidx, centre, radius = obj
        if self._out_of_view(cam, axes, intr, centre, radius):
            return None
        room = self.world.spec.room
        if kind in ("sphere", "disc"):
            box = self._screen_box(cam, *axes, intr, centre, radius)
            if box == (0, 0, self.width, self.height):  # near or reaching behind the camera: bound its cube
                box = self._hull_box(cam, *axes, intr, corners(kind, params))
            inside = (radius <= centre[0] <= room.width - radius and radius <= centre[1] <= room.depth - radius
                      and radius <= centre[2] <= room.wall_height - radius)
        else:
            hull = corners(kind, params)
            box = self._hull_box(cam, *axes, intr, hull)
            lo, hi = hull.min(axis=0), hull.max(axis=0)
            inside = (lo[0] >= 0.0 and lo[1] >= 0.0 and lo[2] >= 0.0 and hi[0] <= room.width and hi[1] <= room.depth
                      and hi[2] <= room.wall_height)
        if box is None:
            return None
        x0, y0, x1, y1 = box
        sub = (slice(y0, y1), slice(x0, x1))
        sx, sy, sz = rays.at(sub)
        t, nx, ny, nz = getattr(shapes, kind)(o, sx, sy, sz, *params)
        zs = zbuf[sub]
        if not self.depth and not inside:
            # reaching through a wall, floor or ceiling: the room's own depth behind it, here only (inside the
            # box, every point of the object is nearer than where its ray leaves the room)
            np.minimum(zs, exit_depth(room, o, sx, sy, sz), out=zs)
        hit = t < zs
        colours.append(bgr(colour))
        oid = len(colours)
        silhouette = int(np.count_nonzero(np.isfinite(t)))
        if hit.any():
            amb = self.world.spec.lighting.ambient
            with np.errstate(invalid="ignore"):  # normals off the shape may be NaN; only hits are kept
                lam = (nx * _LX + ny * _LY + nz * _LZ).astype(np.float32, copy=False)
                # amb + (1 - amb) (0.5 + 0.5 cos), per channel times the colour, rounded and saturated:
                # one C pass over the box, no 3-channel float temporary
                pix = cv2.merge([cv2.convertScaleAbs(lam, alpha=0.5 * (1.0 - amb) * c, beta=(0.5 + 0.5 * amb) * c)
                                 for c in colours[-1]])
            np.copyto(zs, t, where=hit)  # in place, through the views
            np.copyto(ids[sub], np.int16(oid), where=hit)
            cv2.copyTo(pix, hit.view(np.uint8), img8[sub])
            if gloss > 0 and highlights is not None:
                inv = 1.0 / np.sqrt(sx * sx + sy * sy + sz * sz)  # the view direction is -ray
                hx, hy, hz = _LX - sx * inv, _LY - sy * inv, _LZ - sz * inv
                with np.errstate(invalid="ignore"):
                    nh = (nx * hx + ny * hy + nz * hz) / np.sqrt(hx * hx + hy * hy + hz * hz)
                    # cv2.pow: an integer power is a few multiplies, where np.power took logarithms
                    spec_ = np.where(hit, gloss * cv2.pow(np.clip(nh, 0.0, 1.0), _SHININESS), 0.0)
                highlights.append((sub, oid, spec_.astype(np.float32)))
        return oid, x0, y0, x1, y1, silhouette

    def _out_of_view(self, cam, axes, intr: Intrinsics, centre, radius: float) -> bool:
        """Whether the bounding sphere lies wholly behind the camera or beyond a side of the view (2 px out).

        Why: a few float operations, where the hull's screen box costs numpy calls; most of the static
        objects are out of view at any moment.
        """
        fwd, right, down = axes
        v = (centre[0] - cam.x, centre[1] - cam.y, centre[2] - cam.z)
        zc = v[0] * fwd[0] + v[1] * fwd[1] + v[2] * fwd[2]
        if zc + radius <= 0.0:
            return True
        xc = v[0] * right[0] + v[1] * right[1] + v[2] * right[2]
        yc = v[0] * down[0] + v[1] * down[1] + v[2] * down[2]
        # each side plane through the lens: pixel u = -2 is fx x + (cx + 2) z = 0, and so on
        for f, a, c in ((intr.fx, xc, intr.cx + 2.0), (-intr.fx, xc, self.width + 1.0 - intr.cx),
                        (intr.fy, yc, intr.cy + 2.0), (-intr.fy, yc, self.height + 1.0 - intr.cy)):
            if (f * a + c * zc) / math.hypot(f, c) < -radius:
                return True
        return False

    def _hull_box(self, cam, fwd, right, down, intr, pts: np.ndarray):
        """`screen_bounds.hull_box` for this image size (a method, so a test can widen it to the whole frame)."""
        return hull_box(cam, fwd, right, down, intr, pts, self.width, self.height)

    def _screen_box(self, cam, fwd, right, down, intr, centre, radius: float):
        """`screen_bounds.screen_box` for this image size."""
        return screen_box(cam, fwd, right, down, intr, centre, radius, self.width, self.height)

    def _buffers(self, shape: tuple[int, int]) -> dict[str, np.ndarray]:
        """Work arrays for one image size, kept between frames.

        Why: a 320 x 240 float array is 300 KB, above the size the C allocator
        serves from its heap, so each temporary was mapped fresh from the kernel
        and its pages faulted in, which cost as much as the arithmetic itself.
        The room pass writes into these instead (`out=`).
        """
        buf = self._work.get(shape)
        if buf is None:
            buf = {"static_z": np.empty(shape, np.float32)}
            buf.update({k: np.empty(shape, np.int16) for k in ("static_ids", "frame_ids")})
            buf.update({k: np.empty(shape + (3,), np.uint8) for k in ("static8", "frame_img8", "tmp8", "frame8")})
            self._work = {shape: buf}
        return buf

