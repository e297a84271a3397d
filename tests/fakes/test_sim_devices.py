"""Interface-level fakes on the world: base, camera, pan-tilt; faults; and a closed loop that follows the ball."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from core.clock import SimClock
from core.errors import DeviceClosed, DeviceError
from drivers.interfaces import Pollable
from core.types import DriveLimits, PanTiltLimits, Pose2D
from fakes.render import Renderer
from fakes.sim_devices import SimBase, SimCamera, SimPanTilt, lockstep
from fakes.world import World
from fakes.world_file import DEFAULT_WORLD, load_world, world_from_dict

LIMITS = DriveLimits(max_v=0.5, max_w=1.0, max_accel=1.0, max_angular_accel=4.0, wheel_base=0.3)
PT_LIMITS = PanTiltLimits(-1.5, 1.5, -0.5, 0.5, max_pan_rate=1.0, max_tilt_rate=0.5, zoom_min=0.0, zoom_max=1.0)


def _rig(data: dict | None = None, **kw):
    world = World(world_from_dict(data or {"robot": {"x": 2.0, "y": 3.0}}))
    clock = SimClock()
    return world, clock


def _steps(world, clock, n, devices, dt=0.02):
    for _ in range(n):
        lockstep(world, clock, dt, devices)


def test_base_drives_the_body_within_limits_and_reports_odometry():
    world, clock = _rig()
    with SimBase(world, clock, LIMITS) as base:
        assert isinstance(base, Pollable)
        assert world.body.max_accel == 1.0 and world.body.wheel_base == 0.3
        base.drive(2.0, 0.0)  # clipped to 0.5 m/s
        _steps(world, clock, 100, [base])  # 2 s
        st = base.state()
        assert st.timestamp == pytest.approx(2.0) and st.v == pytest.approx(0.5)
        # 0.5 s ramp at 1 m/s^2 covers 0.125 m, then 1.5 s at 0.5 m/s.
        assert st.pose.x == pytest.approx(0.125 + 0.75, abs=0.011) and st.pose.y == pytest.approx(0.0)
        assert st.extra["world_pose"].x == pytest.approx(2.0 + st.pose.x)
        assert st.pose_source == "odometry" and st.bumpers == (False, False, False)
        base.drive(0.0, -5.0)
        _steps(world, clock, 50, [base])
        assert base.state().w == pytest.approx(-1.0)
    assert world.body.cmd_v == 0.0 and world.body.cmd_w == 0.0  # close stopped it
    with pytest.raises(DeviceClosed, match="sim-base"):
        base.drive(0.1, 0.0)


def test_non_finite_command_stops_and_is_logged_once(caplog):
    world, clock = _rig()
    with SimBase(world, clock, LIMITS) as base:
        for bad in ((float("nan"), 0.0), (0.0, float("inf")), (float("-inf"), float("nan"))):
            base.drive(0.3, 0.0)
            assert world.body.cmd_v == 0.3
            base.drive(*bad)
            assert world.body.cmd_v == 0.0 and world.body.cmd_w == 0.0
    assert caplog.text.count("sim-base: drive(") == 1 and "not finite" in caplog.text


def test_bumpers_and_sonar_see_the_wall():
    world, clock = _rig({"room": {"width": 4, "depth": 4}, "robot": {"x": 2.0, "y": 2.0}})
    sonar = [(0.0, 0.2, 0.0, 3.0), (math.pi / 2, 0.0, 0.2, 1.0)]
    with SimBase(world, clock, LIMITS, ranges=sonar) as base:
        base.poll(0.0)
        r_front, r_left = base.state().ranges
        assert r_front.distance == pytest.approx(4.0 - 2.0 - 0.2) and r_left.distance is None  # 1.8 > 1.0
        base.drive(0.5, 0.0)
        _steps(world, clock, 300, [base])
        st = base.state()
        assert st.bumpers == (False, True, False) and st.bumped and st.stalled == (True, True)
        assert st.ranges[0].distance == pytest.approx(0.0, abs=0.01)


def test_sonar_cone_sees_an_obstacle_off_its_axis():
    world, clock = _rig({"room": {"width": 8, "depth": 6}, "robot": {"x": 2.0, "y": 3.0},
                         "obstacles": [{"shape": "cylinder", "x": 3.5, "y": 3.3, "radius": 0.1}]})
    with SimBase(world, clock, LIMITS, ranges=[(0.0, 0.0, 0.0, 3.0), (0.0, 0.0, 0.0, 3.0, 0.02)]) as base:
        base.poll(0.0)
        wide, narrow = base.state().ranges
        centre = math.hypot(1.5, 0.3)
        assert centre - 0.1 - 1e-9 <= wide.distance <= centre  # an echo off the near side of the post
        assert wide.fov == pytest.approx(math.radians(30))
        assert narrow.distance is None  # the 1 deg beam passes beside it; the wall is beyond 3 m
    with pytest.raises(ValueError, match="range mounting"):
        SimBase(world, clock, LIMITS, ranges=[(0.0, 0.0, 0.0)])


def test_base_snapshot_is_taken_when_read_and_equals_the_one_at_the_last_poll():
    """The base is polled every physics step but read once a tick: its sonar cones are cast for the
    reads, not the polls, and a read still reports the world as it was at the last poll."""
    world, clock = _rig({"room": {"width": 8, "depth": 6}, "robot": {"x": 2.0, "y": 3.0}})
    sonar = [(0.0, 0.2, 0.0, 9.0), (0.5, 0.18, 0.1, 5.0)]
    with SimBase(world, clock, LIMITS, ranges=sonar) as base:
        casts = []
        inner = world.raycasts
        world.raycasts = lambda *a: casts.append(1) or inner(*a)
        base.drive(0.4, 0.3)
        _steps(world, clock, 10, [base])
        assert casts == []  # ten polls, nobody read them
        first = base.state()
        assert len(casts) == 1 and base.state() is first  # one batch of rays for all sensors, once
        at_poll = (world.body.x, world.body.y, world.body.theta)
        world.step(0.5)  # the world moves on without a poll: the read must not see it
        st = base.state()
        assert st.timestamp == pytest.approx(0.2) and st.extra["world_pose"] == Pose2D(*at_poll)
        base.poll(clock.advance(0.0))
        _steps(world, clock, 1, [base])
        base.drive(0.0, 0.0)  # the poll's snapshot keeps the speed it was commanded at the poll
        assert base.state().extra["world_pose"] != Pose2D(*at_poll) and world.body.cmd_v == 0.0
        # the front sensor's reading is the nearest of its cone's rays, each as a single raycast gives it
        b = world.body
        sx, sy = b.x + math.cos(b.theta) * 0.2, b.y + math.sin(b.theta) * 0.2
        rays = [world.raycast(sx, sy, b.theta + k * math.radians(30) / 8, 9.0) for k in range(-4, 5)]
        assert base.state().ranges[0].distance == min(r for r in rays if r is not None)


def test_cliff_sensors():
    world, clock = _rig({"robot": {"x": 2.0, "y": 3.0}, "cliffs": [{"x": 2.3, "y": 3.3, "size": [0.4, 0.4]}]})
    with SimBase(world, clock, LIMITS) as base:
        base.poll(0.0)
        assert base.state().cliffs == (True, False, False)  # only the left sensor is over it


def test_battery_drains():
    world, clock = _rig()
    with SimBase(world, clock, LIMITS, battery_voltage=12.5, drain=0.01) as base:
        _steps(world, clock, 50, [base], dt=2.0)
        st = base.state()
        assert st.battery_voltage == pytest.approx(11.5)
        assert st.battery_fraction == pytest.approx((11.5 - 10.5) / (12.7 - 10.5))


def test_base_faults_freeze_then_error():
    world, clock = _rig({"robot": {"x": 2.0, "y": 3.0},
                         "faults": [{"device": "base", "kind": "freeze", "at": 1.0, "duration": 1.0},
                                    {"device": "base", "kind": "error", "at": 3.0}]})
    with SimBase(world, clock, LIMITS) as base:
        base.drive(0.2, 0.0)
        _steps(world, clock, 75, [base])  # t = 1.5: frozen since 1.0
        assert base.state().timestamp == pytest.approx(0.98)
        _steps(world, clock, 50, [base])  # t = 2.5: reporting again
        assert base.state().timestamp == pytest.approx(2.5)
        _steps(world, clock, 30, [base])  # t = 3.1: error
        with pytest.raises(DeviceError, match="sim-base"):
            base.state()
        with pytest.raises(DeviceError):
            base.drive(0.2, 0.0)
        assert world.body.cmd_v == 0.0  # a lost base is stopped


def test_watchdog_stops_a_silent_commander():
    world, clock = _rig()
    with SimBase(world, clock, LIMITS, watchdog=0.5) as base:
        base.drive(0.3, 0.0)
        _steps(world, clock, 20, [base])
        assert world.body.cmd_v == 0.3
        _steps(world, clock, 10, [base])
        assert world.body.cmd_v == 0.0


def test_camera_captures_at_its_rate_with_truth_and_depth():
    world = World(load_world(DEFAULT_WORLD))
    clock = SimClock()
    with SimCamera(world, clock, 160, 120, math.radians(60), fps=10, depth=True) as cam:
        assert cam.latest() is None and cam.has_depth
        assert cam.intrinsics.width == 160 and cam.intrinsics.hfov == pytest.approx(math.radians(60))
        stamps = []
        for _ in range(100):  # 1 s at 100 Hz
            lockstep(world, clock, 0.01, [cam])
            f = cam.latest()
            if f is not None and (not stamps or f.timestamp != stamps[-1]):
                stamps.append(f.timestamp)
        f = cam.latest()
        assert f.seq == len(stamps) == 10
        assert np.allclose(np.diff(stamps), 0.1)
        assert f.image.shape == (120, 160, 3) and f.depth.shape == (120, 160)
        assert f.truth.timestamp == f.timestamp and f.truth.target("ball").visible_fraction == 1.0
        assert f.intrinsics == cam.intrinsics


def test_camera_draws_only_the_frames_it_hands_out_and_each_equals_an_immediate_render():
    """30 fps read at 10 Hz: every frame is captured (counted, stamped, its noise drawn) but only the
    read ones are drawn, and each is bit for bit the frame a renderer drawing at capture makes (with the
    camera's exposure and white-balance loops held: they advance on the frames drawn, see
    test_exposure_loop_advances_on_the_frames_drawn)."""
    spec = load_world(DEFAULT_WORLD, ["camera.auto_exposure.enabled=false", "camera.auto_white_balance.enabled=false"])
    world, twin = World(spec), World(spec)
    clock = SimClock()
    eager = Renderer(twin, 80, 60, math.radians(60))
    with SimCamera(world, clock, 80, 60, math.radians(60), fps=30, depth=True) as cam:
        draws = []
        inner = cam.renderer.draw
        cam.renderer.draw = lambda scene: draws.append(scene.time) or inner(scene)
        expected = {}
        for i in range(60):  # 0.6 s at 100 Hz, the robot turning so the static layer is redrawn too
            world.body.command(0.2, 0.8)
            twin.body.command(0.2, 0.8)
            now = lockstep(world, clock, 0.01, [cam])
            twin.step(0.01)
            if cam._captured is not None and cam._captured[0].time == now:  # captured in this step
                expected[now] = eager.render(now)
            if i % 10 == 9:
                f = cam.latest()
                img, depth, truth = expected[f.timestamp]
                assert np.array_equal(f.image, img) and np.array_equal(f.depth, depth) and f.truth == truth
        assert len(expected) == 18 and cam.latest().seq == 18  # every frame captured...
        assert len(draws) == 6  # ...six drawn


def test_camera_effects_run_on_the_composited_frame_of_each_drawn_frame_before_the_noise():
    world = World(world_from_dict({"camera_noise": {"sigma": 0.0, "shot": 0.0}, "camera": {"jpeg_quality": 0}}))
    clock = SimClock()
    plain = Renderer(World(world.spec), 40, 30, 1.0).render(0.0)[0]
    seen = []

    def dim(img, scene):
        seen.append((img.dtype, img.shape, scene.time))
        return img * np.float32(0.5)

    with SimCamera(world, clock, 40, 30, 1.0, fps=10) as cam:
        cam.renderer.effects.append(dim)
        cam.poll(0.0)
        f = cam.latest()
        assert seen == [(np.float32, (30, 40, 3), 0.0)] and cam.latest() is f  # once per drawn frame
        assert abs(f.image.astype(float) - plain.astype(float) / 2).max() <= 1.0


def test_camera_freeze_and_error():
    world = World(world_from_dict({"faults": [{"device": "camera", "kind": "freeze", "at": 0.5, "duration": 0.5},
                                              {"device": "camera", "kind": "error", "at": 1.5}]}))
    clock = SimClock()
    with SimCamera(world, clock, 40, 30, 1.0, fps=20) as cam:
        _steps(world, clock, 40, [cam], dt=0.02)  # t = 0.8
        frozen = cam.latest()
        assert frozen.timestamp < 0.5
        _steps(world, clock, 20, [cam], dt=0.02)  # t = 1.2
        assert cam.latest().seq > frozen.seq and cam.latest().timestamp > 1.0
        _steps(world, clock, 20, [cam], dt=0.02)  # t = 1.6
        with pytest.raises(DeviceError, match="sim-camera"):
            cam.latest()


def test_pantilt_moves_at_its_rate_and_stays_in_limits():
    world, clock = _rig()
    with SimPanTilt(world, clock, PT_LIMITS) as pt:
        pt.move_to(1.0, 0.25)
        _steps(world, clock, 25, [pt])  # 0.5 s
        st = pt.position()
        assert st.pan == pytest.approx(0.5) and st.tilt == pytest.approx(0.25) and st.moving
        assert world.head.pan == st.pan
        _steps(world, clock, 30, [pt])
        assert pt.position().pan == pytest.approx(1.0) and not pt.position().moving
        pt.move_to(5.0, -5.0, speed=0.5)  # clamped to the mechanical range
        _steps(world, clock, 500, [pt])
        assert (pt.position().pan, pt.position().tilt) == (1.5, -0.5)
        pt.move_rate(-3.0, 0.0)  # clipped to 1 rad/s
        _steps(world, clock, 50, [pt])
        assert pt.position().pan == pytest.approx(0.5)
        pt.stop()
        _steps(world, clock, 10, [pt])
        assert pt.position().pan == pytest.approx(0.5)
        pt.zoom_to(0.5)
        _steps(world, clock, 50, [pt])
        assert world.head.zoom == pytest.approx(0.5)
        assert pt.position().timestamp == pytest.approx(clock.now())


def test_closed_loop_finds_centres_and_follows_the_default_ball():
    """A trivial follower on the rendered image (colour threshold + moments) keeps the ball near 1 m."""
    world = World(load_world(DEFAULT_WORLD))
    world.head.tilt = -0.3  # a 0.5 m high camera must look down to keep a floor ball in view at 1 m
    clock = SimClock()
    base = SimBase(world, clock, DriveLimits(0.6, 1.5, 1.0, 3.0))
    cam = SimCamera(world, clock, 160, 120, math.radians(60), fps=15)
    errors, lost = [], 0
    with base, cam:
        for i in range(30 * 50):  # 30 s at 50 Hz
            lockstep(world, clock, 0.02, [base, cam])
            f = cam.latest()
            if f is None:
                continue
            b, g, r = (f.image[:, :, k].astype(np.int32) for k in range(3))
            m = cv2.moments(((r > 60) & (r > 2 * g + 20) & (r > 2 * b + 20)).astype(np.uint8), binaryImage=True)
            if m["m00"] < 4:
                base.drive(0.0, 0.6)  # search
                lost += clock.now() > 2.0
                continue
            u = m["m10"] / m["m00"]
            bearing = math.atan2(f.intrinsics.cx - u, f.intrinsics.fx)
            dist = 0.2 * f.intrinsics.fx / (2.0 * math.sqrt(m["m00"] / math.pi))  # from apparent diameter
            base.drive(0.8 * (dist - 1.0), 2.0 * bearing)
            if clock.now() > 10.0:
                errors.append(world.truth(0).distance)
    # 3-D distance: 1 m on the floor is 1.08 m from a 0.5 m camera to a 0.1 m high ball centre.
    assert errors and abs(float(np.median(errors)) - 1.08) < 0.15
    assert max(errors) < 1.6 and lost == 0


def test_opening_the_simulated_camera_runs_opencv_on_one_thread():
    """A simulated run takes one core: OpenCV's pool would add hand-offs on 320 x 240 frames, not speed."""
    before = cv2.getNumThreads()
    try:
        cv2.setNumThreads(2)
        with SimCamera(World(world_from_dict({})), SimClock(), 40, 30, 1.0, fps=10):
            assert cv2.getNumThreads() == 1
    finally:
        cv2.setNumThreads(before)
