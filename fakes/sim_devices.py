"""Interface-level fakes backed by the simulated world: a DriveBase, a FrameSource and a PanTilt.

No bytes cross here: these implement the `drivers.interfaces` classes
directly on a `fakes.world.World`, for running the whole robot closed-loop
without any protocol in the way. (Byte-level firmware fakes plug in beside
them and move the same world.) All three are `Pollable`: the simulation
runner, once per step, advances the world and the shared `SimClock` by the
same dt and then calls `poll(now)` on each device (`lockstep` does exactly
that). Scripted faults from the world file (`faults:`) apply here: `freeze`
stops a device reporting (stale timestamps, no new frames), `error` makes it
raise `DeviceError` and stops whatever it moves.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Iterable, Sequence

import cv2
import numpy as np

from core.clock import Clock, SimClock
from core.errors import DeviceError
from drivers.interfaces import DriveBase, FrameSource, PanTilt
from core.types import (BaseState, DeviceInfo, DriveLimits, Frame, Intrinsics, PanTiltLimits, PanTiltState,
                           Pose2D, RangeReading)
from fakes.kinematics import wrap_angle
from fakes.render import Renderer, Scene
from fakes.world import World

log = logging.getLogger(__name__)

_BUMPER_SPLIT = math.pi / 6  # rad: centre bumper covers +-30 deg, left/right out to +-90 deg
_CLIFF_BEARINGS = (0.6, 0.0, -0.6)  # rad: left, centre, right cliff sensors at the body's edge
_DEFAULT_SONAR_FOV = math.radians(30.0)  # rad, matches RangeReading's default
_CONE_SAMPLES = tuple(k / 4.0 for k in range(-4, 5))  # fractions of the half-cone sampled by rays
EMPTY_VOLTS, FULL_VOLTS = 10.5, 12.7  # V: a 12 V lead-acid pack's usable range


def lockstep(world: World, clock: SimClock, dt: float, devices: Iterable[object] = ()) -> float:
    """One simulation step: world and clock advance `dt` s together, then every device is polled."""
    world.step(dt)
    now = clock.advance(dt)
    for d in devices:
        d.poll(now)
    return now


def _finite(name: str, device: str, *values: float) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{device}: {name} got {values}, expected finite numbers")


@dataclass(frozen=True)
class _PollRecord:
    """What a base snapshot needs of the moving world at one poll (the rest is the world file's, and fixed)."""

    time: float
    x: float
    y: float
    theta: float
    radius: float
    v: float
    w: float
    blocked: bool
    cmd_v: float
    contacts: tuple[float, ...]
    solids: tuple


class SimBase(DriveBase):
    """A differential-drive base that is the world's body: odometry, bumpers, cliffs, sonar, battery.

    `ranges` lists sonar/ultrasonic mountings as (angle rad, x m, y m, max_range m[, fov rad]) in
    the robot frame; each reports the nearest echo within its cone (fov default 30 deg). Odometry is exact and, like a real base, starts at (0, 0, 0) at the world's start pose;
    the true world pose is in `state().extra["world_pose"]`. `watchdog` (s), when set, stops the
    body if no drive() arrives for that long, as base firmware does.
    """

    def __init__(self, world: World, clock: Clock, limits: DriveLimits,
                 ranges: Sequence[tuple[float, float, float, float]] = (), battery_voltage: float = 12.5,
                 name: str = "sim-base", watchdog: float | None = None, drain: float = 1e-4) -> None:
        super().__init__(name)
        self.world, self.clock = world, clock
        self._limits = limits
        mounts = []
        for r in ranges:
            r = tuple(float(v) for v in r)
            if len(r) not in (4, 5) or r[3] <= 0 or (len(r) == 5 and not 0.0 <= r[4] < math.pi):
                raise ValueError(f"{name}: range mounting {r} must be (angle rad, x m, y m, max_range m > 0"
                                 f"[, fov rad in 0..pi])")
            mounts.append(r if len(r) == 5 else r + (_DEFAULT_SONAR_FOV,))
        self._ranges = tuple(mounts)
        # every sensor's cone rays in one batch: per ray its mounting (robot frame) and angle offset
        per = len(_CONE_SAMPLES)
        self._ray_x = np.repeat([m[1] for m in mounts], per)
        self._ray_y = np.repeat([m[2] for m in mounts], per)
        self._ray_angle = [(m[0], k * m[4] / 2) for m in mounts for k in _CONE_SAMPLES]
        self._ray_max = np.repeat([m[3] for m in mounts], per)
        self._volts0 = float(battery_voltage)
        self._drain = float(drain)  # V/s
        self._watchdog = watchdog
        self._last_cmd = 0.0
        self._origin = (world.body.x, world.body.y, world.body.theta)
        self._state: BaseState | None = None
        self._pending: _PollRecord | None = None  # the last poll, while nobody has read it

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(kind="base", model="simulated differential drive", firmware="sim", port="sim://world")

    @property
    def limits(self) -> DriveLimits:
        return self._limits

    def _open(self) -> None:
        b, lim = self.world.body, self._limits
        b.max_v, b.max_w = lim.max_v, lim.max_w
        b.max_accel, b.max_angular_accel = lim.max_accel, lim.max_angular_accel
        b.wheel_base = lim.wheel_base
        self._origin = (b.x, b.y, b.theta)
        self._last_cmd = self.clock.now()
        self._state = self._snapshot(self._record(self.clock.now()))
        log.info("%s: open at (%.2f, %.2f, %.2f)", self.name, b.x, b.y, b.theta)

    def _check_usable(self) -> None:
        self._check_not_closed()
        if not self._opened:
            raise DeviceError(f"{self.name}: not open; call open() first")
        if ("base", "error") in self.world.active_faults(self.clock.now()):
            raise DeviceError(f"{self.name}: simulated base fault (world file `faults:`)")

    def _drive(self, v: float, w: float) -> None:
        self._check_usable()
        self.world.body.command(v, w)  # DriveBase.drive() checked and clipped them
        self._last_cmd = self.clock.now()

    def stop(self) -> None:
        self.world.body.command(0.0, 0.0)

    def _state_now(self) -> BaseState:
        self._check_usable()
        self._materialise()
        assert self._state is not None
        return self._state

    def _materialise(self) -> None:
        """Turn the last poll's record into its BaseState, if nobody has yet.

        Why lazily: the base is polled every physics step (200 Hz) but read
        once a tick (20 Hz), and the snapshot (its sonar cones above all) is
        most of a poll's cost. A poll keeps only what the snapshot needs of
        the moving world (the body, its contacts, the solids an echo can come
        from), so the state read later is exactly the one an eager snapshot
        at poll time would have been, however the world moved since. A newer
        poll supersedes an unread one.
        """
        if self._pending is not None:
            rec, self._pending = self._pending, None
            self._state = self._snapshot(rec)

    def poll(self, now: float) -> None:
        if self._closed or not self._opened:
            return
        faults = self.world.active_faults(now)
        if ("base", "error") in faults:
            self.stop()  # a lost base must not keep driving
            return
        if self._watchdog is not None and now - self._last_cmd > self._watchdog:
            self.stop()
        if ("base", "freeze") in faults:
            return
        self._pending = self._record(now)  # an unread earlier one is superseded: nobody can ever see it

    def _record(self, now: float) -> "_PollRecord":
        w, b = self.world, self.world.body
        return _PollRecord(now, b.x, b.y, b.theta, b.radius, b.v, b.w, b.blocked, b.cmd_v, w.contacts(),
                           w.sonar_solids() if self._ranges else ((), ()))

    def _range_readings(self, b: "_PollRecord") -> tuple[RangeReading, ...]:
        """Each sensor's nearest echo anywhere in its cone (the cone sampled by a few rays), all rays in one batch."""
        if not self._ranges:
            return ()
        c, s = math.cos(b.theta), math.sin(b.theta)
        # the same sums as sx = b.x + c * x - s * y, ... per ray, so each ray starts exactly where it did
        sx = b.x + c * self._ray_x - s * self._ray_y
        sy = b.y + s * self._ray_x + c * self._ray_y
        d = self.world.raycasts(sx, sy, [b.theta + a + k for a, k in self._ray_angle], self._ray_max, b.solids)
        d = d.reshape(len(self._ranges), len(_CONE_SAMPLES))
        out = []
        for (angle, x, y, max_range, fov), row in zip(self._ranges, d):
            hits = row[~np.isnan(row)]
            out.append(RangeReading(angle, float(hits.min()) if hits.size else None, x, y, max_range, fov))
        return tuple(out)

    def _snapshot(self, b: "_PollRecord") -> BaseState:
        w, now = self.world, b.time
        bump = [False, False, False]  # left, centre, right (Kobuki's order)
        for a in b.contacts:
            if abs(a) <= _BUMPER_SPLIT:
                bump[1] = True
            elif _BUMPER_SPLIT < a <= math.pi / 2:
                bump[0] = True
            elif -math.pi / 2 <= a < -_BUMPER_SPLIT:
                bump[2] = True
        cliffs = tuple(w.cliff_at(b.x + b.radius * math.cos(b.theta + a), b.y + b.radius * math.sin(b.theta + a))
                       for a in _CLIFF_BEARINGS)
        ranges = self._range_readings(b)
        volts = self._volts0 - self._drain * now
        frac = min(1.0, max(0.0, (volts - EMPTY_VOLTS) / (FULL_VOLTS - EMPTY_VOLTS)))
        ox, oy, oth = self._origin
        co, so = math.cos(oth), math.sin(oth)
        dx, dy = b.x - ox, b.y - oy
        odom = Pose2D(co * dx + so * dy, -so * dx + co * dy, wrap_angle(b.theta - oth))
        stalled = b.blocked and b.cmd_v > 0
        return BaseState(timestamp=now, pose=odom, v=b.v, w=b.w, bumpers=tuple(bump), cliffs=cliffs,
                         wheel_drops=(False, False), ranges=ranges, battery_voltage=volts,
                         battery_fraction=frac, motors_enabled=True, stalled=(stalled, stalled),
                         pose_source="odometry",
                         extra={"world_pose": Pose2D(b.x, b.y, b.theta), "blocked": b.blocked})


class SimCamera(FrameSource):
    """A camera rendering the world at `fps` on the shared clock, with optional aligned depth.

    It captures at its frame rate (every 1/fps s the scene is taken, the frame counted and stamped),
    but draws a captured frame only when `latest()` hands it out: a 30 fps camera read by a 20 Hz loop
    skips drawing the third of its frames nobody sees. A drawn frame is bit-identical to drawing it at
    capture (`fakes.render.Scene`).
    """

    def __init__(self, world: World, clock: Clock, width: int, height: int, hfov: float, fps: float,
                 depth: bool = False, name: str = "sim-camera", zoom_ratio: float = 4.0) -> None:
        super().__init__(name)
        if fps <= 0:
            raise ValueError(f"{name}: fps must be > 0, got {fps}")
        self.world, self.clock = world, clock
        self._size = (int(width), int(height))
        self._hfov, self._fps, self._depth, self._zoom_ratio = float(hfov), float(fps), bool(depth), zoom_ratio
        self._intrinsics = Intrinsics.from_fov(int(width), int(height), float(hfov))
        self._renderer: Renderer | None = None
        self._frame: Frame | None = None
        self._captured: tuple[Scene, int, float, float, bool] | None = None  # not drawn yet: scene, seq, head
        self._seq = 0
        self._next_due: float | None = None
        self.last_capture: float | None = None  # sim time of the newest frame captured (drawn or not): for monitors

    @property
    def intrinsics(self) -> Intrinsics:
        return self._intrinsics

    @property
    def has_depth(self) -> bool:
        return self._depth

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(kind="camera", model="simulated pinhole camera", firmware="sim", port="sim://world",
                          details={"width": self._size[0], "height": self._size[1], "fps": self._fps,
                                   "hfov": self._hfov, "depth": self._depth})

    @property
    def renderer(self) -> Renderer | None:
        return self._renderer

    def _open(self) -> None:
        # One OpenCV thread in a simulated run: the lockstep loop is one thread by design (a run is meant to
        # take one core; `robot scenarios` runs one world per core), and on 320 x 240 frames OpenCV's pool
        # costs more CPU in hand-offs than it saves (bench_sim.py, simulated s per CPU s: 5.2-6.1x with its
        # two threads, 6.8-7.2x with one, docs/readme/performance.md). Process-wide: perception's calls too.
        cv2.setNumThreads(1)
        self._renderer = Renderer(self.world, self._size[0], self._size[1], self._hfov, self._zoom_ratio,
                                  depth=self._depth)

    def poll(self, now: float) -> None:
        """Capture a frame if one is due (every 1/fps s); frozen or failed cameras capture nothing."""
        if self._closed or not self._opened:
            return
        if self.world.active_faults(now) & {("camera", "freeze"), ("camera", "error")}:
            return
        period = 1.0 / self._fps
        if self._next_due is not None and now < self._next_due - 1e-9:
            return
        self._next_due = (now if self._next_due is None else self._next_due) + period
        if self._next_due <= now:  # fell behind: skip, never burst
            self._next_due = now + period
        assert self._renderer is not None
        head = self.world.head
        self._seq += 1
        self._captured = (self._renderer.capture(now), self._seq, head.pan, head.tilt, head.moving)
        self.last_capture = now

    def latest(self) -> Frame | None:
        self._check_not_closed()
        if ("camera", "error") in self.world.active_faults(self.clock.now()):
            raise DeviceError(f"{self.name}: simulated camera fault (world file `faults:`)")
        if self._captured is not None:
            assert self._renderer is not None
            (scene, seq, pan, tilt, moving), self._captured = self._captured, None
            img, depth, truth = self._renderer.draw(scene)
            self._frame = Frame(image=img, timestamp=scene.time, seq=seq,
                                intrinsics=self._renderer.intrinsics_at(scene.zoom), pan=pan, tilt=tilt,
                                camera_moving=moving, depth=depth if self._depth else None, truth=truth)
        return self._frame


class SimPanTilt(PanTilt):
    """A pan-tilt(-zoom) head that moves the world's camera head at its rate limits, in poll(now)."""

    def __init__(self, world: World, clock: Clock, limits: PanTiltLimits, name: str = "sim-pantilt",
                 zoom_rate: float = 1.0) -> None:
        super().__init__(name)
        self.world, self.clock, self._limits = world, clock, limits
        self._zoom_rate = float(zoom_rate)  # fraction of the zoom range per second
        self._goal: tuple[float, float] | None = None
        self._speed = 1.0
        self._rate = (0.0, 0.0)
        self._zoom_goal = world.head.zoom
        self._last = clock.now()
        self._stamp = clock.now()

    @property
    def limits(self) -> PanTiltLimits:
        return self._limits

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(kind="pantilt", model="simulated pan-tilt head", firmware="sim", port="sim://world")

    def _open(self) -> None:
        self._last = self._stamp = self.clock.now()

    def _check_usable(self) -> None:
        self._check_not_closed()
        if ("pantilt", "error") in self.world.active_faults(self.clock.now()):
            raise DeviceError(f"{self.name}: simulated pan-tilt fault (world file `faults:`)")

    def _clamp(self, pan: float, tilt: float) -> tuple[float, float]:
        lim = self._limits
        return min(max(pan, lim.pan_min), lim.pan_max), min(max(tilt, lim.tilt_min), lim.tilt_max)

    def _move_to(self, pan: float, tilt: float, speed: float | None) -> None:
        self._check_usable()
        self._goal = (pan, tilt)  # PanTilt.move_to() checked and clipped them
        self._speed = 1.0 if speed is None else speed
        self._rate = (0.0, 0.0)

    def _move_rate(self, pan_rate: float, tilt_rate: float) -> None:
        self._check_usable()
        self._goal = None
        self._rate = (pan_rate, tilt_rate)

    def stop(self) -> None:
        self._goal = None
        self._rate = (0.0, 0.0)

    def zoom_to(self, fraction: float) -> None:
        self._check_usable()
        _finite("zoom_to(fraction)", self.name, fraction)
        lim = self._limits
        self._zoom_goal = min(max(float(fraction), 0.0), 1.0) if lim.zoom_max > lim.zoom_min else 0.0

    def position(self) -> PanTiltState:
        self._check_usable()
        h = self.world.head
        return PanTiltState(timestamp=self._stamp, pan=h.pan, tilt=h.tilt, moving=h.moving, zoom=h.zoom)

    def poll(self, now: float) -> None:
        dt = now - self._last
        self._last = now
        if self._closed or not self._opened or dt <= 0:
            return
        h, lim = self.world.head, self._limits
        faults = self.world.active_faults(now)
        if ("pantilt", "error") in faults:
            self.stop()
        pan0, tilt0 = h.pan, h.tilt
        if self._goal is not None:
            gp, gt = self._goal
            sp, st = lim.max_pan_rate * self._speed * dt, lim.max_tilt_rate * self._speed * dt
            h.pan = gp if abs(gp - h.pan) <= sp else h.pan + math.copysign(sp, gp - h.pan)
            h.tilt = gt if abs(gt - h.tilt) <= st else h.tilt + math.copysign(st, gt - h.tilt)
        else:
            h.pan, h.tilt = self._clamp(h.pan + self._rate[0] * dt, h.tilt + self._rate[1] * dt)
        zstep = self._zoom_rate * dt
        dz = self._zoom_goal - h.zoom
        h.zoom = self._zoom_goal if abs(dz) <= zstep else h.zoom + math.copysign(zstep, dz)
        h.moving = abs(h.pan - pan0) > 1e-9 or abs(h.tilt - tilt0) > 1e-9
        if ("pantilt", "freeze") not in faults:
            self._stamp = now
