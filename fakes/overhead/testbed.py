"""The simulated testbed: an overhead pinhole camera over a projected table with a fleet of micro cars.

The light model carries the seed's premises, so the tracker faces what the
real testbed's camera saw (seed 003, section 4.1):

- the table shows the projected scene dimly: grey = 12 * room light +
  `projector.gain` * scene level, at most about 90 of 255;
- a car is a real, glossy object: a gloss term from the projector lamp plus
  its albedo times the light falling on it (room light plus the scene's
  colour at the car, so its hue is distorted by the projection); even a black
  car stays above the seed's threshold of 110, its windscreen a little
  darker than its body (which is why the seed needs CLAHE for black cars);
- the windscreen is a dark band across the front half, a smaller rear window
  across the back, so the two halves differ (seed 003, Figure 4.4);
- a hand is a bright, large, non-car shape that hides what it covers;
- room light changes scale the room term; sensor noise and blur on top.

Geometry: the table plane maps to the image by the homography K [r1 r2 t]
of the camera's pose (tilt, roll, yaw, off-centre), so rendering is a warp of
the projected scene plus polygons drawn at sub-pixel precision; the cars'
3 cm of height (parallax) is not modelled. Deterministic: a frame is a pure
function of the world, the seed and its index.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from fakes.overhead.paths import Pose, build
from fakes.overhead.world_file import OverheadWorld

TEX_MM = 2.0          # projected scene texture resolution, mm per texel
_SHIFT = 4            # fillPoly sub-pixel bits
_SUPER = 8            # supersampling of painted polygons (exact edge coverage)
GLOSS = 125.0         # car gloss under the projector lamp, grey levels
ROOM_ON_CAR = 150.0   # room light on a car's albedo at level 1.0
SCENE_ON_CAR = 0.35   # projected light on a car's albedo, per scene level
TABLE_ROOM = 12.0     # the table's grey from room light at level 1.0
FLOOR = 22.0          # grey around the table
SKIN = (0.80, 0.62, 0.52)  # hand albedo, r g b


@dataclass(frozen=True)
class Truth:
    """Ground truth for one car in one frame; `covered` is the fraction hidden by a hand."""

    name: str
    t: float
    x: float
    y: float
    heading: float
    vx: float
    vy: float
    covered: float

    @property
    def visible(self) -> bool:
        return self.covered == 0.0


def camera_homography(world: OverheadWorld) -> np.ndarray:
    """Table metres (x, y, 0) -> image pixels, from the camera's pose and field of view."""
    cam = world.camera
    f = (cam.width / 2.0) / math.tan(math.radians(cam.hfov) / 2.0)
    K = np.array([[f, 0.0, cam.width / 2.0 - 0.5], [0.0, f, cam.height / 2.0 - 0.5], [0.0, 0.0, 1.0]])
    # Camera looking straight down: its x along the table's +x, its y along -y, its z along -z.
    R0 = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]).T  # camera -> world columns
    yaw, tilt, roll = (math.radians(a) for a in (cam.yaw, cam.tilt, cam.roll))
    Rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, math.cos(tilt), -math.sin(tilt)], [0, math.sin(tilt), math.cos(tilt)]])
    Ry = np.array([[math.cos(roll), 0, math.sin(roll)], [0, 1, 0], [-math.sin(roll), 0, math.cos(roll)]])
    R_cw = Rz @ R0 @ Rx @ Ry
    R = R_cw.T
    C = np.array([world.table.width / 2.0 + cam.offset[0], world.table.depth / 2.0 + cam.offset[1], cam.mount_height])
    t = -R @ C
    H = K @ np.column_stack([R[:, 0], R[:, 1], t])
    return H / H[2, 2]


class Testbed:
    """Renders frames and gives the ground truth of one overhead world."""

    def __init__(self, world: OverheadWorld) -> None:
        self.world = world
        self.H = camera_homography(world)              # table m -> image px
        self.size = (world.camera.width, world.camera.height)
        self.paths = [build(c.path, world.seed) for c in world.cars]
        tw = int(round(world.table.width * 1000.0 / TEX_MM))
        th = int(round(world.table.depth * 1000.0 / TEX_MM))
        self.tex_size = (tw, th)
        s = TEX_MM / 1000.0
        # texel (i, j) centre -> table metres ((i + 0.5) s, (j + 0.5) s)
        T = np.array([[s, 0.0, 0.5 * s], [0.0, s, 0.5 * s], [0.0, 0.0, 1.0]])
        self.H_tex = self.H @ T
        self._layout_cache: dict[int, np.ndarray] = {}
        self.fps = world.camera.fps

    # -- time and truth ---------------------------------------------------------------------------

    def times(self) -> np.ndarray:
        n = int(math.floor(self.world.duration * self.fps + 1e-9))
        return np.arange(n) / self.fps

    def poses(self, t: float) -> list[Pose]:
        return [p.pose(t) for p in self.paths]

    def light(self, t: float) -> float:
        keys = self.world.lighting
        if not keys:
            return 1.0
        ts = [k.t for k in keys]
        return float(np.interp(t, ts, [k.level for k in keys]))

    def hands(self, t: float) -> list[np.ndarray]:
        """Hand outlines (table metres) present at t: a palm and an arm reaching in from the far edge."""
        out = []
        for h in self.world.hands:
            end = h.start + h.duration + h.hold
            if not h.start <= t <= end:
                continue
            u = t - h.start
            half = h.duration / 2.0
            f = u / h.duration if u < half else (0.5 if u < half + h.hold else (u - h.hold) / h.duration)
            cx = h.start_at[0] + f * (h.end_at[0] - h.start_at[0])
            cy = h.start_at[1] + f * (h.end_at[1] - h.start_at[1])
            a = np.linspace(0, 2 * math.pi, 24, endpoint=False)
            palm = np.stack([cx + 0.045 * np.cos(a), cy + 0.055 * np.sin(a)], axis=1)
            arm = np.array([[cx - 0.035, cy], [cx + 0.035, cy], [cx + 0.04, self.world.table.depth + 0.3],
                            [cx - 0.04, self.world.table.depth + 0.3]])
            out.append(palm)
            out.append(arm)
        return out

    def truth(self, t: float) -> list[Truth]:
        hands = [h.astype(np.float32) for h in self.hands(t)]
        out = []
        L, W = self.world.car.length, self.world.car.width
        for car, p in zip(self.world.cars, self.poses(t)):
            covered = 0.0
            if hands:
                pts = _car_points(p, L, W)
                inside = sum(1 for q in pts if any(cv2.pointPolygonTest(h, (float(q[0]), float(q[1])), False) >= 0 for h in hands))
                covered = inside / len(pts)
            out.append(Truth(car.name, t, p.x, p.y, p.heading, p.vx, p.vy, covered))
        return out

    # -- rendering --------------------------------------------------------------------------------

    def _layout(self, epoch: int) -> np.ndarray:
        """The scene's static part (background and roads) for one scene epoch (BGR, scene levels)."""
        if epoch in self._layout_cache:
            return self._layout_cache[epoch]
        rng = np.random.default_rng((self.world.seed, epoch, 1))
        tw, th = self.tex_size
        bg = rng.integers(20, 200, 3)
        img = np.empty((th, tw, 3), np.uint8)
        img[:] = bg.astype(np.uint8)
        pr = self.world.projector
        if pr.roads:
            road = tuple(int(v) for v in rng.integers(40, 120, 3))
            step = int(rng.integers(110, 200))
            off = int(rng.integers(0, step))
            wid = 50
            for x in range(off, tw, step):
                cv2.rectangle(img, (x - wid // 2, 0), (x + wid // 2, th), road, -1)
            for y in range(off // 2, th, step):
                cv2.rectangle(img, (0, y - wid // 2), (tw, y + wid // 2), road, -1)
            for x in range(off, tw, step):
                for y in range(0, th, 24):
                    cv2.line(img, (x, y), (x, y + 10), (255, 255, 255), 2)
            for y in range(off // 2, th, step):
                for x in range(0, tw, 24):
                    cv2.line(img, (x, y), (x + 10, y), (255, 255, 255), 2)
        if len(self._layout_cache) > 8:
            self._layout_cache.clear()
        self._layout_cache[epoch] = img
        return img

    def scene(self, t: float) -> np.ndarray:
        """What the projector shows at t (BGR scene levels, table texture)."""
        pr = self.world.projector
        if pr.plain is not None:
            tw, th = self.tex_size
            return np.full((th, tw, 3), pr.plain[::-1], np.uint8)
        epoch = int(t // pr.change_every)
        img = self._layout(epoch).copy()
        rng = np.random.default_rng((self.world.seed, epoch, 2))
        tw, th = self.tex_size
        for k in range(pr.colour_fields):
            col = tuple(int(v) for v in rng.integers(0, 256, 3))
            cx0, cy0 = rng.uniform(0, tw), rng.uniform(0, th)
            ax, ay = rng.uniform(30, 120), rng.uniform(20, 90)
            wx, wy = rng.uniform(-0.6, 0.6, 2)
            cx = int(cx0 + 0.25 * tw * math.sin(wx * t + k))
            cy = int(cy0 + 0.25 * th * math.cos(wy * t + k))
            cv2.ellipse(img, (cx, cy), (int(ax), int(ay)), float(20 * t * wx), 0, 360, col, -1)
        for k in range(pr.pedestrians):
            x0, y0 = rng.uniform(0, tw), rng.uniform(0, th)
            d = rng.uniform(0, 2 * math.pi)
            v = rng.uniform(10, 30)  # texels per second (2-6 cm/s on the table)
            x = int((x0 + v * t * math.cos(d)) % tw)
            y = int((y0 + v * t * math.sin(d)) % th)
            col = tuple(int(c) for c in rng.integers(100, 256, 3))
            cv2.circle(img, (x, y), 7, col, -1)
            cv2.circle(img, (x, y), 4, (40, 40, 40), -1)
        return img

    def render(self, t: float, index: int | None = None, cars: bool = True, board: bool = False) -> np.ndarray:
        """The camera's BGR frame at t (index seeds the sensor noise; default from t and fps)."""
        w = self.world
        L = self.light(t)
        sc = self.board_scene() if board else self.scene(t)
        on_table = cv2.convertScaleAbs(sc, alpha=w.projector.gain, beta=TABLE_ROOM * L)
        fl = FLOOR * L
        frame = cv2.warpPerspective(on_table, self.H_tex, self.size, flags=cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_CONSTANT, borderValue=(fl, fl, fl))
        if cars:
            for car, p in zip(w.cars, self.poses(t)):
                self._draw_car(frame, sc, p, car.colour, L)
            for h in self.hands(t):
                self._draw_hand(frame, sc, h, L)
        if w.camera.blur > 0:
            frame = cv2.GaussianBlur(frame, (0, 0), w.camera.blur)
        if w.camera.noise > 0:
            i = index if index is not None else int(round(t * self.fps))
            cv2.setRNGSeed(int(w.seed * 1_000_003 + i) & 0x7FFFFFFF)
            noise = np.empty(frame.shape, np.int16)
            cv2.randn(noise, 0, w.camera.noise)
            frame = np.clip(frame.astype(np.int16) + noise, 0, 255).astype(np.uint8)
        return frame

    def _tint(self, sc: np.ndarray, x: float, y: float) -> np.ndarray:
        tw, th = self.tex_size
        i = int(np.clip(x * 1000.0 / TEX_MM, 0, tw - 1))
        j = int(np.clip(y * 1000.0 / TEX_MM, 0, th - 1))
        return sc[j, i].astype(np.float64)  # BGR scene level at the point

    def _poly(self, frame: np.ndarray, pts_table: np.ndarray, colour: np.ndarray) -> None:
        """Paint a table polygon with exact area coverage (8x8 supersampling of its box).

        fillPoly alone rounds edges to whole pixels (up to half a pixel of
        bias in a car's centroid); coverage by supersampling gives each edge
        pixel its true share, so the rendered car sits where the truth says.
        """
        p = np.column_stack([pts_table, np.ones(len(pts_table))]) @ self.H.T
        px = p[:, :2] / p[:, 2:3]
        h, w = frame.shape[:2]
        x0, y0 = max(0, int(np.floor(px[:, 0].min())) - 1), max(0, int(np.floor(px[:, 1].min())) - 1)
        x1, y1 = min(w, int(np.ceil(px[:, 0].max())) + 2), min(h, int(np.ceil(px[:, 1].max())) + 2)
        if x1 <= x0 or y1 <= y0:
            return
        S = _SUPER
        cover = np.zeros(((y1 - y0) * S, (x1 - x0) * S), np.uint8)
        # Sub-sample (u, v) has its centre at image ((u + 0.5) / S - 0.5 + x0, ...).
        sub = (px - np.array([x0, y0]) + 0.5) * S - 0.5
        cv2.fillPoly(cover, [np.round(sub * (1 << _SHIFT)).astype(np.int32)], 255, cv2.LINE_8, _SHIFT)
        a = cv2.resize(cover, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA).astype(np.float32)[..., None] / 255.0
        roi = frame[y0:y1, x0:x1].astype(np.float32)
        col = np.clip(np.asarray(colour, dtype=np.float32), 0, 255)
        frame[y0:y1, x0:x1] = np.clip(roi * (1.0 - a) + col * a + 0.5, 0, 255).astype(np.uint8)

    def _draw_car(self, frame: np.ndarray, sc: np.ndarray, p: Pose, rgb: tuple[int, int, int], L: float) -> None:
        Lc, Wc = self.world.car.length, self.world.car.width
        illum = ROOM_ON_CAR * L + SCENE_ON_CAR * self._tint(sc, p.x, p.y)
        gloss = GLOSS * (0.9 + 0.1 * L)
        albedo = np.array(rgb[::-1], dtype=np.float64) / 255.0
        body = gloss + albedo * illum
        glass = 0.75 * gloss + 0.08 * illum
        c, s = math.cos(p.heading), math.sin(p.heading)

        def place(local: list[tuple[float, float]]) -> np.ndarray:
            a = np.array(local) * np.array([Lc, Wc])
            return np.column_stack([p.x + a[:, 0] * c - a[:, 1] * s, p.y + a[:, 0] * s + a[:, 1] * c])

        k = 0.08  # chamfered corners
        outline = [(0.5, 0.5 - k), (0.5 - k, 0.5), (-0.5 + k, 0.5), (-0.5, 0.5 - k),
                   (-0.5, -0.5 + k), (-0.5 + k, -0.5), (0.5 - k, -0.5), (0.5, -0.5 + k)]
        self._poly(frame, place(outline), body)
        self._poly(frame, place([(0.28, 0.36), (0.05, 0.40), (0.05, -0.40), (0.28, -0.36)]), glass)
        self._poly(frame, place([(-0.32, 0.30), (-0.40, 0.28), (-0.40, -0.28), (-0.32, -0.30)]), glass)

    def _draw_hand(self, frame: np.ndarray, sc: np.ndarray, outline: np.ndarray, L: float) -> None:
        c = outline.mean(axis=0)
        illum = ROOM_ON_CAR * L + SCENE_ON_CAR * self._tint(sc, c[0], c[1])
        self._poly(frame, outline, 30.0 + np.array(SKIN[::-1]) * illum)

    # -- calibration board ------------------------------------------------------------------------

    def board_scene(self) -> np.ndarray:
        """The calibration chessboard as the controller projects it (scene levels, table texture)."""
        b = self.world.board
        tw, th = self.tex_size
        img = np.full((th, tw, 3), 255, np.uint8)
        mm = 1000.0 / TEX_MM
        for j in range(b.squares_y):
            for i in range(b.squares_x):
                if (i + j) % 2 == 0:
                    x0 = (b.origin[0] + i * b.square) * mm
                    y0 = (b.origin[1] + j * b.square) * mm
                    x1, y1 = x0 + b.square * mm, y0 + b.square * mm
                    pts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) - 0.5
                    cv2.fillPoly(img, [np.round(pts * (1 << _SHIFT)).astype(np.int32)], (0, 0, 0), cv2.LINE_AA, _SHIFT)
        return img

    def render_board(self) -> np.ndarray:
        """The camera's view of the projected chessboard (no cars on the table)."""
        return self.render(0.0, 0, cars=False, board=True)


def _car_points(p: Pose, L: float, W: float) -> np.ndarray:
    c, s = math.cos(p.heading), math.sin(p.heading)
    loc = [(u * L / 2, v * W / 2) for u in (-0.9, 0.0, 0.9) for v in (-0.9, 0.0, 0.9)]
    return np.array([(p.x + a * c - b * s, p.y + a * s + b * c) for a, b in loc])
