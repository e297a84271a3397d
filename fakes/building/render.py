"""Each building camera's image, drawn from the world's state through its own pinhole model.

The projection here is written for the fake alone (it does not share the
detector's calibration code, so an error in one is not hidden by the other).
A camera looking straight down at yaw psi has the image's top facing floor
direction psi; a tilt turns its view toward that direction. The floor plan is
warped into each view once, with the blocks standing `height` m tall (their
silhouettes drawn over the floor); robots (body and LED strips), people
(waving arms), spurious lights and the markers' reflections on glossy floor
are drawn per frame, each only when the segment from the camera to it passes
through no block (a strip behind a wall is not seen; a ceiling camera sees
over a wall into the corridor beyond only where its line of sight clears the
wall's top).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from fakes.building.spec import BuildingSpec, CameraSpec, RobotSpec

STRIP_BGR = {"R": (40, 40, 245), "B": (245, 90, 30)}
REFLECTION_BGR = {"R": (40, 40, 165), "B": (170, 70, 35)}
MAP_PPM = 25.0  # floor map pixels per metre


def segment_hits_box(a: tuple[float, float, float], b: tuple[float, float, float],
                     lo: tuple[float, float, float], hi: tuple[float, float, float]) -> bool:
    """True when the segment a-b passes through the inside of the box lo-hi (slab test; grazing it does not count)."""
    t0, t1 = 0.0, 1.0
    for k in range(3):
        d = b[k] - a[k]
        if abs(d) < 1e-12:
            if not lo[k] < a[k] < hi[k]:
                return False
            continue
        u, v = (lo[k] - a[k]) / d, (hi[k] - a[k]) / d
        if u > v:
            u, v = v, u
        t0, t1 = max(t0, u), min(t1, v)
        if t0 >= t1:
            return False
    return True


def camera_matrices(cam: CameraSpec, yaw: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """K, R (world to camera) and t for a camera at its pose with the given yaw."""
    f = (cam.width / 2.0) / math.tan(cam.fov / 2.0)
    K = np.array([[f, 0, cam.width / 2.0], [0, f, cam.height / 2.0], [0, 0, 1.0]])
    c, s = math.cos(yaw), math.sin(yaw)
    x_axis = np.array([s, -c, 0.0])
    z_axis = math.cos(cam.tilt) * np.array([0, 0, -1.0]) + math.sin(cam.tilt) * np.array([c, s, 0.0])
    z_axis /= np.linalg.norm(z_axis)
    y_axis = np.cross(z_axis, x_axis)
    R = np.vstack([x_axis, y_axis, z_axis])
    t = -R @ np.array([cam.x, cam.y, cam.z])
    return K, R, t


class CameraView:
    """One camera's renderer: `render(state, rng)` returns a BGR frame, or None while the camera is dead."""

    def __init__(self, spec: BuildingSpec, cam: CameraSpec) -> None:
        self.spec, self.cam = spec, cam
        self.robots: dict[str, RobotSpec] = {r.name: r for r in spec.robots}
        self._yaw: float | None = None
        self._floor = self._floor_map()
        rng = np.random.default_rng(spec.seed * 1000 + sum(map(ord, cam.name)))
        sigma = spec.noise
        self._noise = [np.clip(rng.normal(0, sigma, (cam.height, cam.width, 3)), -3 * sigma, 3 * sigma)
                       for _ in range(4)]
        self._noise_pos = [np.clip(n, 0, 255).astype(np.uint8) for n in self._noise]
        self._noise_neg = [np.clip(-n, 0, 255).astype(np.uint8) for n in self._noise]
        self._k = 0
        eye = (cam.x, cam.y, cam.z)
        # blocks the camera is not inside: the ones that can stand between it and something
        self._boxes = [((b.x0, b.y0, 0.0), (b.x1, b.y1, b.height)) for b in spec.blocks if b.height > 0
                       and not (b.x0 < cam.x < b.x1 and b.y0 < cam.y < b.y1 and cam.z < b.height)]
        self._eye = eye

    def occluded(self, x: float, y: float, z: float) -> bool:
        """True when a block stands between the camera and the point (x, y, z)."""
        return any(segment_hits_box(self._eye, (x, y, z), lo, hi) for lo, hi in self._boxes)

    def _floor_map(self) -> np.ndarray:
        s = self.spec
        w, h = int(s.width * MAP_PPM), int(s.depth * MAP_PPM)
        img = np.full((h, w, 3), (125, 128, 132), np.uint8)
        tile = int(MAP_PPM)
        for ty in range(0, h, tile):
            for tx in range(0, w, tile):
                if (tx // tile + ty // tile) % 2:
                    img[ty:ty + tile, tx:tx + tile] = (112, 116, 120)

        def rect(b, colour):
            x0, x1 = int(b.x0 * MAP_PPM), int(b.x1 * MAP_PPM)
            y0, y1 = int(h - b.y1 * MAP_PPM), int(h - b.y0 * MAP_PPM)
            cv2.rectangle(img, (x0, y0), (x1, y1), colour, -1)

        for b in s.glossy:
            rect(b, (150, 152, 155))
        for b in s.blocks:
            rect(b, (55, 55, 60))
        return img

    def _setup(self, yaw: float) -> None:
        self.K, self.R, self.t = camera_matrices(self.cam, yaw)
        h_map = self._floor.shape[0]
        # map pixel -> world floor point -> image
        M = np.array([[1 / MAP_PPM, 0, 0], [0, -1 / MAP_PPM, h_map / MAP_PPM], [0, 0, 1.0]])
        H = self.K @ np.column_stack([self.R[:, 0], self.R[:, 1], self.t]) @ M
        self._bg = cv2.warpPerspective(self._floor, H, (self.cam.width, self.cam.height),
                                       flags=cv2.INTER_LINEAR, borderValue=(20, 20, 20))
        for lo, hi in self._boxes:  # a standing block hides the floor behind it: its silhouette, top lit
            corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (0.0, hi[2])])
            px = self.project(corners)
            if px is None:
                continue
            hull = cv2.convexHull(np.round(px * 16).astype(np.int32))
            cv2.fillConvexPoly(self._bg, hull, (48, 48, 52), cv2.LINE_AA, shift=4)
            self._poly(self._bg, corners[[1, 3, 7, 5]], (70, 70, 76))  # the top face
        self._yaw = yaw

    def project(self, pts: np.ndarray) -> np.ndarray | None:
        """World points (N, 3) to pixels (N, 2); None if any lies behind the camera."""
        pc = pts @ self.R.T + self.t
        if np.any(pc[:, 2] <= 0.05):
            return None
        return (pc[:, :2] / pc[:, 2:3]) * [self.K[0, 0], self.K[1, 1]] + [self.K[0, 2], self.K[1, 2]]

    def _poly(self, img, pts, colour) -> None:
        px = self.project(pts)
        if px is None:
            return
        if np.all(px[:, 0] < -50) or np.all(px[:, 0] > self.cam.width + 50) or \
                np.all(px[:, 1] < -50) or np.all(px[:, 1] > self.cam.height + 50):
            return
        cv2.fillConvexPoly(img, np.round(px * 16).astype(np.int32), colour, cv2.LINE_AA, shift=4)

    @staticmethod
    def _rect(cx, cy, z, angle, length, width) -> np.ndarray:
        c, s = math.cos(angle), math.sin(angle)
        fx, fy, rx, ry = c * length / 2, s * length / 2, s * width / 2, -c * width / 2
        return np.array([[cx + fx + rx, cy + fy + ry, z], [cx + fx - rx, cy + fy - ry, z],
                         [cx - fx - rx, cy - fy - ry, z], [cx - fx + rx, cy - fy + ry, z]])

    @staticmethod
    def _disc(cx, cy, z, r, n=12) -> np.ndarray:
        a = np.linspace(0, 2 * math.pi, n, endpoint=False)
        return np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a), np.full(n, z)])

    def strip_centres(self, robot: RobotSpec, x: float, y: float, theta: float) -> list[tuple[str, float, float]]:
        """(colour, x, y) of each strip of a robot's marker on the floor plane (front row first)."""
        c, s = math.cos(theta), math.sin(theta)
        n_rows, n_cols = len(robot.rows), len(robot.rows[0])
        out = []
        L = robot.strip_length
        for r, row in enumerate(robot.rows):
            for k, colour in enumerate(row):
                u = (k - (n_cols - 1) / 2.0) * 0.8 * L  # right of centre
                v = ((n_rows - 1) / 2.0 - r) * 2.0 * L  # ahead of centre
                out.append((colour, x + v * c + u * s, y + v * s - u * c))
        return out

    def render(self, state: dict, rng: np.random.Generator | None = None) -> np.ndarray | None:
        cams = state.get("cameras", {})
        info = cams.get(self.cam.name, {"alive": True, "yaw": self.cam.yaw})
        if not info["alive"]:
            return None
        if self._yaw != info["yaw"]:
            self._setup(info["yaw"])
        img = self._bg.copy()
        t = state["t"]
        for r in state["robots"]:
            spec = self.robots[r["name"]]
            x, y, th = r["x"], r["y"], r["theta"]
            h = spec.marker_height
            if any(g.x0 < x < g.x1 and g.y0 < y < g.y1 for g in self.spec.glossy):
                for colour, sx, sy in self.strip_centres(spec, x, y, th):
                    if not self.occluded(sx, sy, -h):
                        self._poly(img, self._rect(sx, sy, -h, th, spec.strip_length * 1.2,
                                                   spec.strip_width * 2.5), REFLECTION_BGR[colour])
            if not self.occluded(x, y, h - 0.02):
                self._poly(img, self._disc(x, y, h - 0.02, spec.radius, 16), (60, 58, 55))
            for colour, sx, sy in self.strip_centres(spec, x, y, th):
                if not self.occluded(sx, sy, h):
                    self._poly(img, self._rect(sx, sy, h, th, spec.strip_length, spec.strip_width),
                               STRIP_BGR[colour])
        for p in state["people"]:
            if self.occluded(p["x"], p["y"], 1.4):
                continue
            r, g, b = p["colour"]
            self._poly(img, self._disc(p["x"], p["y"], 1.4, 0.25), (b, g, r))
            self._poly(img, self._disc(p["x"], p["y"], 1.7, 0.11), (120, 150, 190))
            if p["waving"]:
                a = p["theta"] + math.pi / 2 + 0.8 * math.sin(2 * math.pi * 1.5 * t)
                ax, ay = p["x"] + 0.45 * math.cos(a), p["y"] + 0.45 * math.sin(a)
                self._poly(img, self._rect(ax, ay, 1.75, a, 0.6, 0.1), (b, g, r))
        for l in state["lights"]:
            if self.occluded(l["x"], l["y"], l["z"]):
                continue
            bgr = STRIP_BGR[l["colour"]]
            if abs(l["length"] - l["width"]) < 1e-6:
                self._poly(img, self._disc(l["x"], l["y"], l["z"], l["length"] / 2), bgr)
            else:
                self._poly(img, self._rect(l["x"], l["y"], l["z"], l["angle"], l["length"], l["width"]), bgr)
        if self.spec.noise > 0:
            k = self._k = (self._k + 1) % 4
            cv2.add(img, self._noise_pos[k], dst=img)
            cv2.subtract(img, self._noise_neg[k], dst=img)
        return img

    def visible(self, x: float, y: float, z: float, margin: float = 8.0) -> bool:
        """True when the point at height z is inside the image and no block stands in front of it (truth)."""
        return self.sees(x, y, z, margin) and not self.occluded(x, y, z)

    def sees(self, x: float, y: float, z: float, margin: float = 8.0) -> bool:
        """True when the floor-plane point at height z is inside the image (walls aside: see `visible`)."""
        if self._yaw is None:
            self._setup(self.cam.yaw)
        px = self.project(np.array([[x, y, z]]))
        if px is None:
            return False
        u, v = px[0]
        return margin <= u <= self.cam.width - margin and margin <= v <= self.cam.height - margin
