"""Identity kept when a same-coloured twin crosses IN FRONT of the followed ball (issue 5 point 9, issue 6).

On the simulated world's ray-cast camera (fakes/render.py): the camera looks
at a red ball 1 m ahead while an identical ball rolls across 0.55 m ahead,
between camera and target, so it hides part of the target, merges with it
into one blob and is about three times its area in the image. The tracker
must not be dragged off with the twin: the followed id stays the same, and
once the twin has gone the followed track is back on the original ball.
"""

import math

import numpy as np
import pytest

from core.schema import load
from fakes.render import Renderer
from fakes.world import World
from fakes.world_file import WorldSpec
from vision.acquire import learn_target_colour
from vision.config import PerceptionConfig, TargetConfig
from vision.distance import DepthDistanceConfig, SizeDistanceConfig
from vision.pipeline import Pipeline
from vision.types import Rect

FPS = 20.0  # the robot configs' loop rate: larger steps per frame than the 30 fps accuracy tests


def crossing_world(ball_speed=0.0, twin_speed=0.5, twin_x=4.05):
    # Camera at x 3.58 (robot 3.5 + 0.08 forward), looking +x; ball 1 m ahead, twin ~0.5 m ahead.
    ball_path = ({"waypoints": [[4.5, 3.0]]} if ball_speed == 0.0 else
                 {"waypoints": [[4.5, 2.85], [4.5, 3.3]], "speed": ball_speed, "loop": False})
    spec = {
        "duration": 10.0, "robot": {"x": 3.5, "y": 3.0, "theta": 0.0},
        "room": {"width": 8.0, "depth": 6.0, "floor": {"texture": "checker", "tile": 0.5}},
        "targets": [
            {"name": "ball", "shape": "ball", "colour": [220, 30, 30], "size": 0.2, "path": ball_path},
            {"name": "twin", "shape": "ball", "colour": [220, 30, 30], "size": 0.2,
             "path": {"waypoints": [[twin_x, 2.4], [twin_x, 3.7]], "speed": twin_speed, "loop": False,
                      "start_delay": 0.4}},
        ],
        "lighting": {"drift": {"amplitude": 0.05, "period": 30.0}},
        "camera_noise": {"sigma": 2.0},
    }
    w = World(load(WorldSpec, spec), seed=3)
    w.head.height, w.head.forward, w.head.tilt = 0.35, 0.08, math.radians(-15.0)
    return w


def run(w, width, height, seconds, **cfg):
    r = Renderer(w, width, height, math.radians(60.0))
    pipe, out = None, []
    while w.time < seconds:
        img, depth, truth = r.render(w.time)
        if pipe is None:
            bx, by, bw, bh = truth.target("ball").box
            colour = learn_target_colour(img, Rect(bx, by, bw, bh))
            cfg.setdefault("distance", SizeDistanceConfig(size_m=0.2, measure="diameter"))
            pipe = Pipeline(PerceptionConfig(target=TargetConfig(colours=[colour], shape="round", min_area=40),
                                             **cfg), r.intrinsics)
        per = pipe.process(img, w.time, tilt=w.head.tilt, depth=depth)
        out.append((w.time, per, truth))
        w.step(1.0 / FPS)
    return out


def check_identity(results, tol_px):
    """One followed id throughout; on the ball (within `tol_px`) whenever it is wholly in view and
    clear of the twin; and the twin really did merge with the ball (the test is about something)."""
    ids = {per.followed_id for _, per, _ in results if per.followed_id is not None}
    assert len(ids) == 1, f"followed ids {sorted(ids)}"
    merged = 0
    errs = []
    first = next(i for i, (_, per, _) in enumerate(results) if per.followed is not None)
    assert results[first][0] <= 0.3  # acquired within the persistence interval and a frame
    for t, per, truth in results[first:]:
        ball, twin = truth.target("ball"), truth.target("twin")
        if ball.visible_fraction < 0.999:
            merged += 1
            continue
        if twin.box is not None and ball.box is not None and _touch(twin.box, ball.box):
            continue
        assert per.followed is not None, f"nothing followed at {t:.2f} s"
        errs.append(math.dist(per.followed.centroid, ball.centre))
        assert errs[-1] < tol_px, f"followed track {errs[-1]:.1f} px off the ball at {t:.2f} s"
    assert merged >= 5  # the twin hid part of the ball for at least a quarter second
    return errs


def _touch(a, b, pad=2):
    return not (a[0] > b[0] + b[2] + pad or b[0] > a[0] + a[2] + pad or a[1] > b[1] + b[3] + pad
                or b[1] > a[1] + a[3] + pad)


@pytest.mark.parametrize("size", [(424, 240), (320, 240), (160, 120)])
@pytest.mark.parametrize("tracker", ["kalman", "mosse", "predictive"])
def test_twin_crossing_in_front_does_not_take_the_followed_identity(tracker, size):
    w = crossing_world()
    results = run(w, *size, 3.3, tracker=tracker)
    errs = check_identity(results, tol_px=3.0 * size[0] / 320)
    assert np.median(errs) < 2.0
    # The twin's side of the crossing is over: the followed track sits on the ball again.
    t, per, truth = results[-1]
    assert truth.target("twin").box is None or not _touch(truth.target("twin").box, truth.target("ball").box)
    assert math.dist(per.followed.centroid, truth.target("ball").centre) < 2.0


@pytest.mark.parametrize("tracker", ["kalman", "mosse"])
def test_twin_crossing_in_front_of_a_moving_ball(tracker):
    # The ball moves across the other way (0.15 m/s at 1 m); its velocity carries it through the merge.
    w = crossing_world(ball_speed=0.15)
    check_identity(run(w, 320, 240, 3.3, tracker=tracker), tol_px=4.0)


def test_slow_twin_hides_the_ball_longer_than_max_misses():
    # At 0.2 m/s the twin covers part of the ball for well over 10 frames (the miss limit).
    w = crossing_world(twin_speed=0.25)
    results = run(w, 320, 240, 5.6)
    check_identity(results, tol_px=3.0)
    hidden = sum(1 for _, _, tr in results if tr.target("ball").visible_fraction < 0.999)
    assert hidden > 10


def test_depth_ranging_reports_the_target_not_the_twin_in_front():
    # With distance from depth (seed 001's RGB-D), the twin's near surface must not become the target's range.
    w = crossing_world()
    results = run(w, 424, 240, 3.3, distance=DepthDistanceConfig(offset=0.1))
    for t, per, truth in results:
        f = per.followed
        if f is not None and f.distance is not None:
            assert f.distance == pytest.approx(truth.target("ball").distance, rel=0.1), f"at {t:.2f} s"
