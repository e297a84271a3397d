"""The simulated world: a room, the robot's body and camera head, scripted targets, obstacles, faults.

`World` implements `fakes.kinematics.WorldView`, so the interface-level fakes
here (`fakes.sim_devices`) and the byte-level firmware fakes both move its
body and read its sensors. It owns all the scenario's randomness
(`np.random.default_rng(seed)`, no globals): the same world file and seed give
the same trajectory and the same images to the bit. Time is the sum of the
`step(dt)` calls; the simulation runner steps the world and the shared
`SimClock` together.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from fakes import shapes
from fakes.kinematics import CameraHead, DiffDriveBody, wrap_angle
from fakes.paths import ScriptedPath
from fakes.world_file import ObstacleSpec, OccluderSpec, TargetSpec, WorldSpec

log = logging.getLogger(__name__)

CONTACT_MARGIN = 0.005  # m: the body counts as touching within this gap
_ROOM_EPS = 1e-3  # m: the camera is kept this far inside the walls


@dataclass
class SimTarget:
    """A target as it is now. `visible` means it exists at this time (see `World.truth` for line of sight)."""

    name: str
    shape: str
    colour: tuple[int, int, int]  # RGB 0..255
    size: float  # m
    spec: TargetSpec
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0  # m, height of the centre ground truth reports
    heading: float = 0.0  # rad, direction of travel
    visible: bool = True
    speed: float = 0.0  # m/s over the last world step (ground truth for the summary's speed bins)


@dataclass(frozen=True)
class TargetTruth:
    """Where a target really is relative to the robot: distance (m) camera to target centre, bearing (rad,
    relative to the robot's heading, + left), and whether nothing opaque lies between camera and centre."""

    name: str
    distance: float
    bearing: float
    visible: bool
    x: float
    y: float
    z: float


@dataclass(frozen=True)
class CameraPose:
    """Camera optical centre in the world (m) and its absolute yaw/pitch (rad)."""

    x: float
    y: float
    z: float
    yaw: float
    pitch: float


def _active(s, now: float) -> bool:
    return now >= s.appear_at and (s.disappear_at is None or now < s.disappear_at)


def _panel_ends(o: OccluderSpec) -> tuple[tuple[float, float], tuple[float, float]]:
    hx, hy = 0.5 * o.width * math.cos(o.angle), 0.5 * o.width * math.sin(o.angle)
    return (o.x - hx, o.y - hy), (o.x + hx, o.y + hy)


def _rays_circle(x: np.ndarray, y: np.ndarray, ux: np.ndarray, uy: np.ndarray, cx: float, cy: float,
                 r: float) -> np.ndarray:
    """`shapes.ray_2d_circle` over arrays of rays, inf for a miss (same operations, same results)."""
    ox, oy = x - cx, y - cy
    b = ox * ux + oy * uy
    c = ox * ox + oy * oy - r * r
    disc = b * b - c
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    inside = np.where(c > 0.0, np.inf, 0.0)  # a ray pointing away: a miss, unless it starts inside
    return np.where(disc < 0.0, np.inf, np.where(t < 0.0, inside, t))


def _rays_box(x: np.ndarray, y: np.ndarray, ux: np.ndarray, uy: np.ndarray, lo, hi) -> np.ndarray:
    """`shapes.ray_2d_box` over arrays of rays, inf for a miss (same operations, same results)."""
    t_near = np.full(x.shape, -np.inf)
    t_far = np.full(x.shape, np.inf)
    miss = np.zeros(x.shape, bool)
    for p, u, a, b in ((x, ux, lo[0], hi[0]), (y, uy, lo[1], hi[1])):
        flat = np.abs(u) < 1e-12
        miss |= flat & ((p < a) | (p > b))
        t1, t2 = (a - p) / u, (b - p) / u
        t_near = np.where(flat, t_near, np.maximum(t_near, np.minimum(t1, t2)))
        t_far = np.where(flat, t_far, np.minimum(t_far, np.maximum(t1, t2)))
    miss |= (t_near > t_far) | (t_far < 0.0)
    return np.where(miss, np.inf, np.maximum(0.0, t_near))


def _box_lohi(o: ObstacleSpec) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    return ((o.x - o.size[0] / 2, o.y - o.size[1] / 2, 0.0), (o.x + o.size[0] / 2, o.y + o.size[1] / 2, o.height))


class World:
    """The scenario's state at `time` (s): body, head, targets; sensors answered from geometry."""

    def __init__(self, spec: WorldSpec, seed: int | None = None, body: DiffDriveBody | None = None,
                 head: CameraHead | None = None) -> None:
        self.spec = spec
        self.seed = spec.seed if seed is None else int(seed)
        self.rng = np.random.default_rng(self.seed)
        noise_seed = spec.camera_noise.seed if spec.camera_noise.seed is not None else self.seed
        self.noise_rng = np.random.default_rng([noise_seed, 1])
        self.body = body if body is not None else DiffDriveBody()
        self.head = head if head is not None else CameraHead()
        # The world file owns the scenario, so it places whatever body it is given.
        self.body.x, self.body.y, self.body.theta = spec.robot.x, spec.robot.y, wrap_angle(spec.robot.theta)
        self.time = 0.0
        self._paths = [ScriptedPath(t.path) for t in spec.targets]
        self.targets = [SimTarget(t.name, t.shape, t.colour, t.size, t) for t in spec.targets]
        self._contacts: tuple[float, ...] = ()
        self._contacts_at: tuple | None = None  # `_contacts_key()` when `_contacts` was worked out
        self._solid_targets = any(t.spec.solid for t in self.targets)
        self._clearance: tuple[float, float, float, float] | None = None  # (time, x, y, distance) of the last
        self._solids_at: float | None = None
        self._solids: tuple[tuple, tuple, tuple, tuple] = ((), (), (), ())
        self._update_targets()
        self._contacts = self._compute_contacts()

    # ----------------------------------------------------------------- time
    def step(self, dt: float) -> None:
        """Advance `dt` seconds: targets along their paths, the body under its limits, kept out of solids."""
        if dt < 0:
            raise ValueError(f"World.step: dt must be >= 0 s, got {dt}")
        self.time += dt
        self._update_targets(dt)
        b = self.body
        px, py = b.x, b.y
        b.blocked, b.blocked_rear = self._blocked(self._contacts_now())
        b.step(dt)
        if self._penetrates(b.x, b.y, b.radius):
            x, y = self._push_out(b.x, b.y, b.radius)
            # Pressed against it: the body stops touching it (its wheels slip), or stays put in a tight corner.
            b.x, b.y = (x, y) if not self._penetrates(x, y, b.radius) else (px, py)
        self._contacts = self._compute_contacts()
        b.blocked, b.blocked_rear = self._blocked(self._contacts)

    def _update_targets(self, dt: float = 0.0) -> None:
        for tgt, path in zip(self.targets, self._paths):
            x0, y0 = tgt.x, tgt.y
            tgt.x, tgt.y, tgt.heading = path.at(self.time)
            tgt.speed = math.hypot(tgt.x - x0, tgt.y - y0) / dt if dt > 0 else 0.0
            tgt.z = tgt.spec.centre_height
            tgt.visible = _active(tgt.spec, self.time)

    # ------------------------------------------------------------ geometry
    def active_obstacles(self, now: float | None = None) -> list[ObstacleSpec]:
        t = self.time if now is None else now
        return [o for o in self.spec.obstacles if _active(o, t)]

    def active_occluders(self, now: float | None = None) -> list[OccluderSpec]:
        t = self.time if now is None else now
        return [o for o in self.spec.occluders if _active(o, t)]

    def _static_solids(self) -> tuple[tuple, tuple, tuple, tuple]:
        """Footprints of the obstacles present now: (circles, rects, sonar circles, sonar rects).

        Obstacles only appear and vanish with the world's time, so they are
        gathered once per time step rather than once per ray (a base's sonar
        cone asks for them dozens of times a step).
        """
        if self._solids_at != self.time:
            obs = self.active_obstacles()
            circles = tuple((o.x, o.y, o.radius, o.sonar) for o in obs if o.shape == "cylinder")
            rects = tuple((((o.x - o.size[0] / 2, o.y - o.size[1] / 2), (o.x + o.size[0] / 2, o.y + o.size[1] / 2)),
                           o.sonar) for o in obs if o.shape == "box")
            self._solids = (tuple(c[:3] for c in circles), tuple(r[0] for r in rects),
                            tuple(c[:3] for c in circles if c[3]), tuple(r[0] for r in rects if r[1]))
            self._solids_at = self.time
        return self._solids

    def _circles(self, sonar: bool = False) -> list[tuple[float, float, float]]:
        out = list(self._static_solids()[2 if sonar else 0])
        out += [(t.x, t.y, t.size / 2.0) for t in self.targets if t.spec.solid and t.visible]
        return out

    def _rects(self, sonar: bool = False) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        return list(self._static_solids()[3 if sonar else 1])

    def _closest_points(self, x: float, y: float) -> list[tuple[float, float, float]]:
        """(distance, px, py) from (x, y) to the nearest point of each wall and solid footprint."""
        w, d = self.spec.room.width, self.spec.room.depth
        out = [(x, 0.0, y), (w - x, w, y), (y, x, 0.0), (d - y, x, d)]
        static = self._static_solids()
        circles = static[0]
        if any(t.spec.solid for t in self.targets):  # as _circles(): the obstacles, then the solid targets
            circles = circles + tuple((t.x, t.y, t.size / 2.0) for t in self.targets if t.spec.solid and t.visible)
        for cx, cy, r in circles:
            dist = math.hypot(x - cx, y - cy)
            if dist > 1e-12:
                out.append((dist - r, cx + (x - cx) * r / dist, cy + (y - cy) * r / dist))
            else:
                out.append((-r, cx + r, cy))
        for (x0, y0), (x1, y1) in static[1]:
            qx, qy = min(max(x, x0), x1), min(max(y, y0), y1)
            if qx == x and qy == y:  # inside: nearest edge
                dd = min(x - x0, x1 - x, y - y0, y1 - y)
                out.append((-dd, qx, qy))
            else:
                out.append((math.hypot(x - qx, y - qy), qx, qy))
        return out

    def _push_out(self, x: float, y: float, r: float) -> tuple[float, float]:
        """Move a disc of radius r out of every wall and solid it overlaps, to just touching (a few passes
        settle corners). Leaves it touching, so bumpers and contacts() see the obstacle."""
        for _ in range(3):
            moved = False
            for dist, qx, qy in self._closest_points(x, y):
                if dist >= r - 1e-9:
                    continue
                ex, ey = x - qx, y - qy
                n = math.hypot(ex, ey)
                if n < 1e-12:
                    continue
                sign = -1.0 if dist < 0 else 1.0  # centre inside: leave through the nearest surface point
                x, y = qx + sign * ex / n * r, qy + sign * ey / n * r
                moved = True
            if not moved:
                break
        return x, y

    def _penetrates(self, x: float, y: float, r: float) -> bool:
        return any(dist < r - 1e-9 for dist, _, _ in self._closest_points(x, y))

    def _contacts_key(self) -> tuple:
        """Everything the contact pass depends on: the body's pose and size, the solids present."""
        b = self.body
        solids = self._static_solids()
        moving = tuple((t.x, t.y, t.size) for t in self.targets if t.spec.solid and t.visible) \
            if self._solid_targets else ()
        return (b.x, b.y, b.theta, b.radius, solids[0], solids[1], moving)

    def _contacts_now(self) -> tuple[float, ...]:
        """The contacts at the start of a step: those the last step ended with while none of what they depend
        on has changed (the usual case: the body moves only in `step`, the obstacles rarely), else anew.

        Why: the contact pass is a third of a physics step, and a step made it twice.
        """
        c, key = self._clearance, self._contacts_key()
        if c is not None and self._contacts_at == key:
            self._clearance = (self.time,) + c[1:]
            return self._contacts
        return self._compute_contacts(key)

    def _compute_contacts(self, key: tuple | None = None) -> tuple[float, ...]:
        b = self.body
        self._contacts_at = self._contacts_key() if key is None else key
        out = []
        nearest = math.inf
        for dist, px, py in self._closest_points(b.x, b.y):
            nearest = min(nearest, dist)
            if dist <= b.radius + CONTACT_MARGIN:
                out.append(wrap_angle(math.atan2(py - b.y, px - b.x) - b.theta))
        self._clearance = (self.time, b.x, b.y, nearest)
        return tuple(out)

    def clearance(self) -> float:
        """Distance (m) from the body's centre to the nearest wall or solid footprint now (< 0: inside one).

        Why: a range sensor mounted `m` m from the centre cannot read under `d` unless something lies
        within `d + m` of the centre, so a caller that needs only "is anything under d?" (the summary's
        stop-latency hazard, every physics step) can skip casting rays while this is larger. Kept from
        the contact pass at the end of each step; recomputed if the body was moved since.
        """
        b, c = self.body, self._clearance
        if c is None or c[0] != self.time or c[1] != b.x or c[2] != b.y:
            return min(dist for dist, _, _ in self._closest_points(b.x, b.y))
        return c[3]

    @staticmethod
    def _blocked(contacts: tuple[float, ...]) -> tuple[bool, bool]:
        """(ahead, behind): whether a contact stops the body driving forward, or backward."""
        return (any(abs(a) < math.pi / 2 - 1e-6 for a in contacts),
                any(abs(a) > math.pi / 2 + 1e-6 for a in contacts))

    def contacts(self) -> tuple[float, ...]:
        """Bearings (robot frame, rad, + left) at which the body touches a wall or solid right now."""
        return self._contacts

    def raycast(self, x: float, y: float, angle: float, max_range: float) -> float | None:
        """Floor-plane distance (m) from (x, y) along world `angle` to the first wall or solid; None past max_range."""
        ux, uy = math.cos(angle), math.sin(angle)
        w, d = self.spec.room.width, self.spec.room.depth
        best = math.inf
        # Walls: the exit of the room box (the sensor is inside it).
        for p, u, hi in ((x, ux, w), (y, uy, d)):
            if u > 1e-12:
                best = min(best, (hi - p) / u)
            elif u < -1e-12:
                best = min(best, -p / u)
        for cx, cy, r in self._circles(sonar=True):
            t = shapes.ray_2d_circle(x, y, ux, uy, cx, cy, r)
            if t is not None:
                best = min(best, t)
        for lo, hi in self._rects(sonar=True):
            t = shapes.ray_2d_box(x, y, ux, uy, lo, hi)
            if t is not None:
                best = min(best, t)
        best = max(0.0, best)
        return best if best <= max_range else None

    def sonar_solids(self) -> tuple[tuple[tuple[float, float, float], ...], tuple]:
        """What an echo can come from now besides the walls: (circles (x, y, r), rects (lo, hi)) in the floor plane.

        A value, so a device can keep the world as it was at a poll and cast its rays later (`raycasts`).
        """
        return tuple(self._circles(sonar=True)), self._static_solids()[3]

    def raycasts(self, xs: np.ndarray, ys: np.ndarray, angles: np.ndarray, max_ranges: np.ndarray,
                 solids: tuple | None = None) -> np.ndarray:
        """`raycast` for many rays at once: floor-plane distances (m) as float64, NaN where `raycast` gives None.

        Why: a base's sonar ring samples each cone with several rays every
        step; one numpy pass over all of them replaces a Python loop per ray.
        The arithmetic is `raycast`'s own, operation for operation, so each
        distance is bit-identical to it (the direction's cos/sin come from
        `math`, as there: numpy's vectorised trig may differ in the last bit).
        `solids` (from `sonar_solids()`, default: now) is the world to cast into.
        """
        circles, rects = self.sonar_solids() if solids is None else solids
        x = np.asarray(xs, np.float64).ravel()
        y = np.asarray(ys, np.float64).ravel()
        ang = np.asarray(angles, np.float64).ravel()
        ux = np.array([math.cos(a) for a in ang], np.float64)
        uy = np.array([math.sin(a) for a in ang], np.float64)
        w, d = self.spec.room.width, self.spec.room.depth
        best = np.full(x.shape, np.inf)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # flat rays: discarded by where
            for p, u, hi in ((x, ux, w), (y, uy, d)):
                wall = np.where(u > 1e-12, (hi - p) / u, np.where(u < -1e-12, -p / u, np.inf))
                np.minimum(best, wall, out=best)
            for cx, cy, r in circles:
                np.minimum(best, _rays_circle(x, y, ux, uy, cx, cy, r), out=best)
            for lo, hi in rects:
                np.minimum(best, _rays_box(x, y, ux, uy, lo, hi), out=best)
        np.maximum(best, 0.0, out=best)
        best[best > np.broadcast_to(np.asarray(max_ranges, np.float64).ravel(), best.shape)] = np.nan
        return best

    def cliff_at(self, x: float, y: float) -> bool:
        """True inside a declared cliff area or outside the room."""
        if not (0.0 <= x <= self.spec.room.width and 0.0 <= y <= self.spec.room.depth):
            return True
        return any(abs(x - c.x) <= c.size[0] / 2 and abs(y - c.y) <= c.size[1] / 2 for c in self.spec.cliffs)

    # ------------------------------------------------------------- camera
    def camera_pose(self) -> CameraPose:
        """Where the camera is now: body pose + head mounting (forward offset, height) + pan/tilt."""
        b, h = self.body, self.head
        room = self.spec.room
        x = b.x + h.forward * math.cos(b.theta)
        y = b.y + h.forward * math.sin(b.theta)
        x = min(max(x, _ROOM_EPS), room.width - _ROOM_EPS)
        y = min(max(y, _ROOM_EPS), room.depth - _ROOM_EPS)
        z = min(max(h.height, _ROOM_EPS), room.wall_height - _ROOM_EPS)
        return CameraPose(x, y, z, b.theta + h.pan, h.tilt)

    def light_gain(self, now: float | None = None) -> float:
        """Brightness multiplier at `now` s: base brightness with its sinusoidal drift."""
        t = self.time if now is None else now
        lt = self.spec.lighting
        return lt.brightness * (1.0 + lt.drift.amplitude * math.sin(2.0 * math.pi * t / lt.drift.period))

    def line_of_sight(self, a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
        """True if no occluder, obstacle or solid distractor lies on the segment a-b (m)."""
        d = [np.array([b[k] - a[k]]) for k in range(3)]
        limit = 1.0 - 1e-6
        for o in self.active_occluders():
            p0, p1 = _panel_ends(o)
            if shapes.panel(a, *d, p0, p1, o.bottom, o.height)[0][0] < limit:
                return False
        for o in self.active_obstacles():
            if o.shape == "box":
                lo, hi = _box_lohi(o)
                t = shapes.box(a, *d, lo, hi)[0][0]
            else:
                t = shapes.cylinder(a, *d, o.x, o.y, o.radius, 0.0, o.height)[0][0]
            if t < limit:
                return False
        return True

    def find_target(self, name_or_index: str | int = 0) -> SimTarget:
        if isinstance(name_or_index, int):
            try:
                return self.targets[name_or_index]
            except IndexError:
                raise KeyError(f"world has {len(self.targets)} target(s), no index {name_or_index}") from None
        for t in self.targets:
            if t.name == name_or_index:
                return t
        raise KeyError(f"no target named {name_or_index!r}; targets: {[t.name for t in self.targets]}")

    def truth(self, name_or_index: str | int = 0) -> TargetTruth:
        """Ground truth for one target now, relative to the robot and its camera."""
        tgt = self.find_target(name_or_index)
        cam = self.camera_pose()
        dist, bearing = self.range_bearing(name_or_index)
        seen = tgt.visible and self.line_of_sight((cam.x, cam.y, cam.z), (tgt.x, tgt.y, tgt.z))
        return TargetTruth(tgt.name, dist, bearing, seen, tgt.x, tgt.y, tgt.z)

    def range_bearing(self, name_or_index: str | int = 0) -> tuple[float, float]:
        """(distance m from the camera, bearing rad from the body's heading) of one target now: `truth`
        without its line-of-sight test, which the run's metrics read every tick and never use."""
        tgt = self.find_target(name_or_index)
        cam = self.camera_pose()
        dist = math.dist((cam.x, cam.y, cam.z), (tgt.x, tgt.y, tgt.z))
        return dist, wrap_angle(math.atan2(tgt.y - cam.y, tgt.x - cam.x) - self.body.theta)

    def active_faults(self, now: float | None = None) -> set[tuple[str, str]]:
        """Scripted faults in force at `now` s, as (device, kind): ("camera", "freeze"), ("base", "error"), ..."""
        t = self.time if now is None else now
        return {(f.device, f.kind) for f in self.spec.faults if f.active(t)}
