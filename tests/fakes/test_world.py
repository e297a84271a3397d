"""The simulated world: determinism, scripted paths, kinematics limits, collisions, raycasts, occlusion, faults."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.clock import SimClock
from fakes.kinematics import DiffDriveBody
from fakes.paths import ScriptedPath
from fakes.render import Renderer
from fakes.world import World
from fakes.world_file import DEFAULT_WORLD, PathSpec, load_world, world_from_dict


def _world(data: dict, **kw) -> World:
    return World(world_from_dict(data), **kw)


def _run(seed: int, steps: int = 300):
    """Drive a scripted command sequence on a SimClock; return the trajectory and the rendered images."""
    world = World(load_world(DEFAULT_WORLD), seed=seed)
    clock = SimClock()
    cam = Renderer(world, 80, 60, math.radians(60))
    traj, images = [], []
    for i in range(steps):
        world.body.command(0.4 * math.sin(i * 0.05), 0.8 * math.cos(i * 0.031))
        world.step(0.02)
        now = clock.advance(0.02)
        traj.append((world.body.x, world.body.y, world.body.theta, world.body.v, world.body.w,
                     world.targets[0].x, world.targets[0].y))
        if i % 25 == 0:
            images.append(cam.render(now)[0])
    return traj, images


def test_same_seed_same_trajectory_and_images_to_the_bit():
    t1, im1 = _run(7)
    t2, im2 = _run(7)
    assert t1 == t2  # float equality, not approx
    assert all(np.array_equal(a, b) for a, b in zip(im1, im2))
    _, im3 = _run(8)
    assert not all(np.array_equal(a, b) for a, b in zip(im1, im3))  # the seed drives the noise


def test_target_reaches_each_waypoint_at_the_stated_speed():
    pts = [(1.0, 1.0), (4.0, 1.0), (4.0, 5.0)]
    spec = PathSpec(waypoints=pts, speed=0.5, loop=False, start_delay=2.0, pause=1.0)
    path = ScriptedPath(spec)
    assert path.at(0.0)[:2] == (1.0, 1.0) and path.at(2.0)[:2] == (1.0, 1.0)
    # Leg 1: pause 1 s, then 3 m at 0.5 m/s.
    assert path.at(2.0 + 1.0 + 6.0)[:2] == pytest.approx((4.0, 1.0))
    assert path.at(2.0 + 1.0 + 3.0)[:2] == pytest.approx((2.5, 1.0))
    # Leg 2: pause 1 s at (4, 1), then 4 m north.
    assert path.at(9.5)[:2] == pytest.approx((4.0, 1.0))
    assert path.at(10.0 + 8.0)[:2] == pytest.approx((4.0, 5.0))
    assert path.at(100.0)[:2] == (4.0, 5.0)  # not looping: stays at the end
    x0, y0, heading = path.at(12.0)
    x1, y1, _ = path.at(12.1)
    assert math.hypot(x1 - x0, y1 - y0) / 0.1 == pytest.approx(0.5)
    assert heading == pytest.approx(math.pi / 2)


def test_target_speed_is_ground_truth_over_each_step_and_reaches_the_frame_truth():
    w = _world({"robot": {"x": 1.0, "y": 3.0}, "targets": [
        {"name": "ball", "shape": "ball", "colour": [220, 30, 30], "size": 0.2,
         "path": {"waypoints": [[3.0, 3.0], [5.0, 3.0]], "speed": 0.4, "start_delay": 1.0}}]})
    assert w.targets[0].speed == 0.0
    for _ in range(50):
        w.step(0.01)
    assert w.targets[0].speed == 0.0  # waiting out its start delay
    for _ in range(100):
        w.step(0.01)
    assert w.targets[0].speed == pytest.approx(0.4)
    tp = Renderer(w, 80, 60, math.radians(60)).render(w.time)[2].target(0)
    assert tp.speed == pytest.approx(0.4) and (tp.x, tp.y) == (w.targets[0].x, w.targets[0].y)


def test_looping_path_comes_back_and_repeats():
    path = ScriptedPath(PathSpec(waypoints=[(1, 1), (3, 1), (3, 2)], speed=1.0, loop=True))
    lap = 2.0 + 1.0 + math.hypot(2, 1)
    assert path.lap_time == pytest.approx(lap)
    assert path.at(lap)[:2] == pytest.approx((1.0, 1.0))
    assert path.at(lap + 2.5)[:2] == pytest.approx(path.at(2.5)[:2])


def test_still_target_with_one_waypoint():
    w = _world({"targets": [{"path": {"waypoints": [[2, 3]], "speed": 0.0}}]})
    w.step(5.0)
    assert (w.targets[0].x, w.targets[0].y) == (2.0, 3.0)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 8), st.floats(0, 6)), min_size=1, max_size=5),
       st.floats(0.05, 2.0), st.booleans(), st.floats(0, 2), st.floats(0, 100))
def test_path_never_exceeds_its_speed(pts, speed, loop, pause, t):
    path = ScriptedPath(PathSpec(waypoints=pts, speed=speed, loop=loop, pause=pause))
    dt = 0.05
    (x0, y0, _), (x1, y1, _) = path.at(t), path.at(t + dt)
    assert math.hypot(x1 - x0, y1 - y0) <= speed * dt + 1e-6
    assert 0.0 <= x0 <= 8.0 and 0.0 <= y0 <= 6.0


def test_acceleration_limits_are_honoured():
    body = DiffDriveBody(max_accel=0.5, max_angular_accel=1.0)
    w = _world({"robot": {"x": 1.0, "y": 3.0}}, body=body)
    body.command(1.0, 2.0)
    prev_v, prev_w = 0.0, 0.0
    for _ in range(50):  # 1 s in 20 ms steps
        w.step(0.02)
        assert body.v - prev_v <= 0.5 * 0.02 + 1e-12
        assert body.w - prev_w <= 1.0 * 0.02 + 1e-12
        prev_v, prev_w = body.v, body.w
    assert body.v == pytest.approx(0.5) and body.w == pytest.approx(1.0)


def test_box_obstacle_blocks_the_body_and_is_felt_ahead():
    w = _world({"robot": {"x": 1.0, "y": 3.0, "theta": 0.0},
                "obstacles": [{"shape": "box", "x": 3.0, "y": 3.0, "size": [1.0, 1.0]}]})
    w.body.command(0.5, 0.0)
    for _ in range(400):
        w.step(0.02)
    face = 2.5
    assert w.body.x == pytest.approx(face - w.body.radius, abs=1e-9)  # right up to it, not into it
    assert w.body.blocked
    assert len(w.contacts()) == 1 and abs(w.contacts()[0]) < 1e-6  # straight ahead
    w.body.command(-0.3, 0.0)  # backing away is allowed
    for _ in range(50):
        w.step(0.02)
    assert w.body.x < face - w.body.radius - 0.1 and not w.body.blocked and w.contacts() == ()


def test_a_step_reuses_the_last_contacts_only_while_nothing_they_depend_on_changed(monkeypatch):
    """The contact pass runs once a step while the body moves only in `step`; moved from outside, or an
    obstacle appearing, makes the start of the next step work them out anew (and block the body)."""
    w = _world({"robot": {"x": 1.0, "y": 3.0, "theta": 0.0},
                "obstacles": [{"shape": "box", "x": 3.0, "y": 1.0, "size": [1.0, 1.0], "appear_at": 1.0}]})
    calls = []
    real = w._compute_contacts
    monkeypatch.setattr(w, "_compute_contacts", lambda *a: calls.append(w.time) or real(*a))
    w.body.command(0.2, 0.0)
    for _ in range(10):
        w.step(0.02)
    assert len(calls) == 10  # one a step, not two
    w.body.command(0.0, 0.0)
    for _ in range(5):
        w.step(0.02)
    w.body.x, w.body.y = 2.5 - w.body.radius, 3.0 - 2.0  # put against where the box will be, from outside
    del calls[:]
    w.step(0.02)
    assert len(calls) == 2 and not w.body.blocked  # moved: worked out anew; the box is not there yet
    while w.time < 1.0 - 1e-9:
        w.step(0.02)
    w.body.command(0.3, 0.0)
    w.step(0.02)
    assert w.body.blocked and len(w.contacts()) == 1  # it appeared: felt at the start of the step
    assert w.body.x == pytest.approx(2.5 - w.body.radius, abs=1e-9)


_CLUTTER = {"room": {"width": 4, "depth": 3}, "robot": {"x": 0.6, "y": 1.5},
            "obstacles": [{"shape": "box", "x": 2.0, "y": 1.5, "size": [0.6, 0.4]},
                          {"shape": "cylinder", "x": 3.0, "y": 0.6, "radius": 0.3},
                          {"shape": "box", "x": 3.5, "y": 2.6, "size": [1.0, 0.8], "appear_at": 3.0}]}


@settings(max_examples=30, deadline=None)
@given(st.lists(st.tuples(st.floats(-1.5, 1.5), st.floats(-4, 4)), min_size=1, max_size=8))
def test_body_never_enters_walls_or_obstacles(commands):
    w = _world(_CLUTTER, body=DiffDriveBody(max_accel=3.0, max_angular_accel=8.0))
    for v, om in commands:
        w.body.command(v, om)
        for _ in range(25):
            w.step(0.04)
            assert min(d for d, _, _ in w._closest_points(w.body.x, w.body.y)) >= w.body.radius - 1e-6


def test_driving_at_a_wall_at_an_angle_stops_touching_it():
    w = _world({"room": {"width": 4, "depth": 4}, "robot": {"x": 2.0, "y": 3.0, "theta": math.radians(60)}})
    w.body.command(0.4, 0.0)
    for _ in range(300):
        w.step(0.02)
    assert w.body.y == pytest.approx(4.0 - w.body.radius)
    contact = w.contacts()
    assert len(contact) == 1 and contact[0] == pytest.approx(math.radians(30))  # wall to the front left


def test_walls_and_cylinders_block_too():
    w = _world({"room": {"width": 4, "depth": 4}, "robot": {"x": 2.0, "y": 2.0, "theta": math.pi / 2},
                "obstacles": [{"shape": "cylinder", "x": 0.5, "y": 2.0, "radius": 0.2}]})
    w.body.command(0.5, 0.0)
    for _ in range(300):
        w.step(0.02)
    assert w.body.y == pytest.approx(4.0 - w.body.radius, abs=0.02) and w.body.y <= 4.0 - w.body.radius
    w.body.x, w.body.y, w.body.theta = 1.5, 2.0, math.pi
    w.step(0.0)
    for _ in range(200):
        w.step(0.02)
    assert w.body.x >= 0.5 + 0.2 + w.body.radius - 1e-9
    assert any(abs(a) < 0.05 for a in w.contacts())


def test_raycast_distances():
    w = _world({"room": {"width": 8, "depth": 6}, "robot": {"x": 1, "y": 1},
                "obstacles": [{"shape": "box", "x": 5.0, "y": 3.0, "size": [1.0, 2.0]},
                              {"shape": "cylinder", "x": 2.0, "y": 5.0, "radius": 0.5, "appear_at": 10}]})
    assert w.raycast(1.0, 3.0, 0.0, 10.0) == pytest.approx(3.5)  # to the box's west face
    assert w.raycast(1.0, 3.0, math.pi, 10.0) == pytest.approx(1.0)  # west wall
    assert w.raycast(1.0, 3.0, math.pi / 2, 10.0) == pytest.approx(3.0)  # north wall
    assert w.raycast(1.0, 3.0, 0.0, 3.0) is None  # beyond max_range
    assert w.raycast(2.0, 1.0, math.pi / 2, 10.0) == pytest.approx(5.0)  # cylinder not there yet
    w.step(10.0)
    assert w.raycast(2.0, 1.0, math.pi / 2, 10.0) == pytest.approx(3.5)
    toward_centre = math.atan2(5.0 - 1.0, 2.0 - 1.0)
    assert w.raycast(1.0, 1.0, toward_centre, 10.0) == pytest.approx(math.hypot(1.0, 4.0) - 0.5)


@settings(max_examples=80, deadline=None)
@given(st.floats(0.3, 7.7), st.floats(0.3, 5.7), st.floats(-math.pi, math.pi))
def test_raycast_in_an_empty_room_ends_on_a_wall(x, y, angle):
    w = _world({"room": {"width": 8, "depth": 6}})
    d = w.raycast(x, y, angle, 100.0)
    hx, hy = x + d * math.cos(angle), y + d * math.sin(angle)
    on_wall = min(abs(hx), abs(hx - 8.0), abs(hy), abs(hy - 6.0))
    assert on_wall < 1e-6 and -1e-6 <= hx <= 8 + 1e-6 and -1e-6 <= hy <= 6 + 1e-6
    assert w.raycast(x, y, angle, d * 0.999) is None


_SOLIDS = {"room": {"width": 8, "depth": 6},
           "obstacles": [{"shape": "box", "x": 5.0, "y": 3.0, "size": [1.0, 2.0]},
                         {"shape": "cylinder", "x": 2.0, "y": 5.0, "radius": 0.5},
                         {"shape": "box", "x": 1.5, "y": 1.5, "size": [0.4, 0.4], "sonar": False},
                         {"shape": "cylinder", "x": 6.5, "y": 1.0, "radius": 0.3, "appear_at": 5.0}],
           "targets": [{"name": "p", "shape": "person", "colour": [200, 40, 40], "size": 0.4, "solid": True,
                        "path": {"waypoints": [[3.0, 2.0]]}}]}
_AXES = st.sampled_from([0.0, math.pi / 2, math.pi, -math.pi / 2, 3 * math.pi / 2])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-0.5, 8.5), st.floats(-0.5, 6.5), st.one_of(st.floats(-7.0, 7.0), _AXES),
                          st.floats(0.05, 12.0)), min_size=1, max_size=30),
       st.sampled_from([0.0, 6.0]))
def test_batched_raycasts_equal_single_raycasts_to_the_bit(rays, t):
    """Starts inside solids, outside the room, along the axes (the flat-slab branches): each batched
    distance is exactly the single ray's, NaN where that gives None."""
    w = _world(_SOLIDS)
    w.step(t)
    xs, ys, angles, ranges = (np.array(v) for v in zip(*rays))
    got = w.raycasts(xs, ys, angles, ranges)
    want = [w.raycast(*r) for r in rays]
    assert got.shape == (len(rays),)
    for g, e in zip(got, want):
        assert (math.isnan(g) and e is None) or g == e


def test_raycasts_see_obstacles_appear_and_ignore_those_hidden_from_sonar():
    w = _world(_SOLIDS)
    up = w.raycasts([6.5, 1.0], [0.2, 1.5], [math.pi / 2, 0.0], [10.0, 10.0])
    assert up[0] == pytest.approx(5.8) and up[1] == pytest.approx(7.0)  # no post yet; through the unechoed box
    w.step(5.0)
    assert w.raycasts([6.5], [0.2], [math.pi / 2], [10.0])[0] == pytest.approx(0.5)  # the post appeared at 5 s
    assert math.isnan(w.raycasts([6.5], [0.2], [math.pi / 2], [0.4])[0])  # past max_range


def test_occluder_hides_the_target_in_truth_until_it_goes():
    w = _world({"robot": {"x": 1.0, "y": 3.0},
                "targets": [{"name": "ball", "path": {"waypoints": [[5.0, 3.0]]}}],
                "occluders": [{"x": 3.0, "y": 3.0, "width": 1.0, "height": 1.5, "angle": math.pi / 2,
                               "disappear_at": 5.0}]})
    t = w.truth("ball")
    assert not t.visible
    assert t.distance == pytest.approx(math.hypot(4.0, 0.5 - 0.1))
    assert t.bearing == pytest.approx(0.0)
    w.step(5.0)
    assert w.truth("ball").visible


def test_truth_bearing_is_relative_to_robot_heading_left_positive():
    w = _world({"robot": {"x": 4.0, "y": 3.0, "theta": math.pi / 2},
                "targets": [{"path": {"waypoints": [[2.0, 5.0]]}}]})
    assert w.truth(0).bearing == pytest.approx(math.pi / 4)


def test_range_bearing_is_the_truths_distance_and_bearing_without_a_line_of_sight_test(monkeypatch):
    """The run's metrics read only distance and bearing every tick: they get them without the segment test."""
    w = _world({"robot": {"x": 1.0, "y": 3.0, "theta": 0.3},
                "targets": [{"name": "ball", "path": {"waypoints": [[5.0, 3.5]]}}],
                "occluders": [{"x": 3.0, "y": 3.0, "width": 1.0, "height": 1.5, "angle": math.pi / 2}]})
    t = w.truth("ball")
    calls = []
    monkeypatch.setattr(w, "line_of_sight", lambda a, b: calls.append((a, b)) or True)
    assert w.range_bearing("ball") == (t.distance, t.bearing) and w.range_bearing(0) == (t.distance, t.bearing)
    assert calls == []


def test_targets_appear_and_disappear():
    w = _world({"targets": [{"appear_at": 2.0, "disappear_at": 4.0}]})
    seen = []
    for _ in range(6):
        seen.append((w.targets[0].visible, w.truth().visible))
        w.step(1.0)
    assert [a for a, _ in seen] == [False, False, True, True, False, False]
    assert seen == [(a, a) for a, _ in seen]


def test_faults_are_active_in_their_window():
    w = _world({"faults": [{"device": "camera", "kind": "freeze", "at": 2.0, "duration": 1.0},
                           {"device": "base", "kind": "error", "at": 5.0}]})
    assert w.active_faults(1.9) == set()
    assert w.active_faults(2.0) == {("camera", "freeze")}
    assert w.active_faults(3.0) == set()
    assert w.active_faults(100.0) == {("base", "error")}
    w.step(5.5)
    assert w.active_faults() == {("base", "error")}


def test_cliffs():
    w = _world({"cliffs": [{"x": 3.0, "y": 3.0, "size": [1.0, 0.5]}]})
    assert w.cliff_at(3.4, 3.2) and not w.cliff_at(3.6, 3.0) and w.cliff_at(-0.1, 1.0)


def test_bad_target_name():
    w = _world({"targets": [{"name": "ball"}]})
    with pytest.raises(KeyError, match="ball"):
        w.truth("cup")


def test_obstacle_hidden_from_sonar_still_blocks_the_body() -> None:
    base = {"robot": {"x": 1.0, "y": 3.0, "theta": 0.0}}
    seen = _world({**base, "obstacles": [{"shape": "box", "x": 2.0, "y": 3.0, "size": [0.2, 1.0]}]})
    hidden = _world({**base, "obstacles": [{"shape": "box", "x": 2.0, "y": 3.0, "size": [0.2, 1.0], "sonar": False}]})
    assert seen.raycast(1.0, 3.0, 0.0, 3.0) == pytest.approx(0.9)
    assert hidden.raycast(1.0, 3.0, 0.0, 3.0) is None or hidden.raycast(1.0, 3.0, 0.0, 3.0) > 2.0
    hidden.body.command(0.3, 0.0)
    for _ in range(1000):
        hidden.step(0.01)
    assert hidden.body.x < 1.9 - hidden.body.radius + 0.02
    assert hidden.contacts()


@settings(max_examples=60, deadline=None)
@given(st.floats(0.25, 7.75), st.floats(0.25, 5.75), st.sampled_from([0.0, 6.0]))
def test_clearance_is_the_distance_to_the_nearest_wall_or_solid(x, y, t):
    """No ray from inside a disc of radius clearance() around the body's centre can hit anything closer
    than its edge: the disc reaches the nearest solid, and holds none."""
    w = _world(_SOLIDS)
    w.step(t)
    w.body.x, w.body.y = x, y  # moved from the outside: the value kept from the step must not be used
    c = w.clearance()
    walls = min(x, 8.0 - x, y, 6.0 - y)
    assert c <= walls + 1e-12
    for a in np.linspace(-math.pi, math.pi, 73):
        d = w.raycast(x, y, float(a), 100.0)
        assert d is None or d >= c - 1e-9  # sonar sees a subset of the solids: never nearer than clearance
    if c > w.body.radius + 0.01:  # a step does not push the body out of anything: it stays put
        w.step(0.0)
        assert (w.body.x, w.body.y) == (x, y) and w.clearance() == c  # the value the step's contact pass kept
