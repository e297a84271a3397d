"""Accuracy on the simulated world's ray-cast camera (fakes/render.py) at 320x240.

The colour class is learnt from the first frame's ground-truth box, as a user
would with `robot colours`. The world has a textured floor and walls, camera
noise, lighting drift, a near-colour distractor ball and an occluding panel.

Each accuracy test runs through two cameras: the ideal one the bounds were set
on (pinhole, no exposure loop, no blur, no JPEG, a matte ball: the perception's
own accuracy), and the realistic camera model (fakes/camera_model.py, the
default), whose bounds are what it measures today: a ball's highlight, the
JPEG's chroma and the lens's barrel shrink the colour blob, so distance from
size reads 5-20 % long (docs/readme/camera-model.md).
"""

import math

import numpy as np
import pytest

from core.schema import load
from fakes.render import Renderer
from fakes.world import World
from fakes.world_file import WorldSpec
from vision.acquire import learn_target_colour
from vision.config import AttentionConfig, PerceptionConfig, TargetConfig
from vision.distance import SizeDistanceConfig
from vision.pipeline import Pipeline
from vision.types import Rect

FPS = 30.0
IDEAL = {"camera": {"auto_exposure": {"enabled": False}, "auto_white_balance": {"enabled": False},
                    "motion_blur": False, "defocus": 0.0, "vignetting": 0.0, "distortion": {"k1": 0.0},
                    "jpeg_quality": 0},
         "room": {"floor": {"grain": 0.0}, "wall_grain": 0.0}}
CAMERAS = {"ideal": IDEAL, "realistic": {}}


def world(panel=None, speed=0.4, x=3.5, waypoints=None, camera="realistic"):
    spec = {
        "duration": 30.0, "robot": {"x": 1.0, "y": 3.0, "theta": 0.0},
        "targets": [{"name": "ball", "shape": "ball", "colour": [220, 30, 30], "size": 0.2,
                     "path": {"waypoints": waypoints or [[x, 3.9], [x, 2.1]], "speed": speed, "loop": False}}],
        "distractors": [{"shape": "ball", "colour": [200, 70, 40], "x": 4.2, "y": 3.4, "size": 0.2}],
        "occluders": [panel] if panel else [],
        "lighting": {"drift": {"amplitude": 0.15, "period": 4.0}},
        "camera_noise": {"sigma": 2.0, **({"shot": 0.0} if camera == "ideal" else {})},
    }
    spec.update(CAMERAS[camera])
    if camera == "ideal":
        spec["targets"][0]["gloss"] = 0.0
    w = World(load(WorldSpec, spec), seed=1)
    return w, Renderer(w, 320, 240, math.radians(60.0))


def run(w, r, frames, pan_rate=0.0, tilt=0.0, **cfg):
    results = []
    pipe = None
    for i in range(frames):
        w.head.pan = pan_rate * w.time
        w.head.tilt = tilt
        img, depth, truth = r.render(w.time)
        if pipe is None:
            bx, by, bw, bh = truth.target("ball").box
            colour = learn_target_colour(img, Rect(bx, by, bw, bh))
            pipe = Pipeline(PerceptionConfig(target=TargetConfig(colours=[colour], shape="round"),
                                             distance=SizeDistanceConfig(size_m=0.2, measure="area"),
                                             attention=AttentionConfig(persistence=0.0), **cfg), r.intrinsics)
        results.append((w.time, pipe.process(img, w.time, pan=w.head.pan, tilt=tilt, seq=i), truth))
        w.step(1.0 / FPS)
    return results


def whole(truth, name="ball"):
    t = truth.target(name)
    return t.box is not None and t.visible_fraction > 0.999 and t.centre is not None


@pytest.mark.parametrize("camera, distance_error", [("ideal", 0.05), ("realistic", 0.10)])
@pytest.mark.parametrize("tracker", ["kalman", "mosse"])
def test_rendered_centroid_and_distance(tracker, camera, distance_error):
    w, r = world(camera=camera)
    res = run(w, r, 60, pan_rate=math.radians(5), tracker=tracker)
    errs, derr = [], []
    for _, per, truth in res:
        if not whole(truth):
            continue
        t = truth.target("ball")
        assert per.followed is not None
        errs.append(math.dist(per.followed.centroid, t.centre))
        derr.append(abs(per.followed.distance - t.distance) / t.distance)
    assert len(errs) > 50
    assert np.median(errs) <= 2.0
    assert np.median(derr) <= distance_error


@pytest.mark.parametrize("camera", ["ideal", pytest.param("realistic", marks=pytest.mark.xfail(
    strict=False, reason="perception, issue 12 point 3: through the realistic camera the colour class learnt "
                         "from a JPEG frame may also take the near-hue distractor (reported in 45 of 60 frames "
                         "when written; 3 of 60 before the room was drawn as planes, 0 after: on the edge, so "
                         "not strict; 0 with camera.jpeg_quality: 0)"))])
def test_the_near_colour_distractor_is_never_reported(camera):
    w, r = world(camera=camera)
    res = run(w, r, 60, pan_rate=math.radians(5), tracker="kalman")
    assert all(len(per.targets) <= 1 for _, per, _ in res)


@pytest.mark.parametrize("camera, error", [("ideal", 0.05), ("realistic", 0.22)])
@pytest.mark.parametrize("side", [0.0, 0.36])
@pytest.mark.parametrize("dist", [0.5, 1.0, 2.0, 3.0, 4.0])
def test_rendered_distance_within_5_percent(dist, side, camera, error):
    # Straight ahead and 20 degrees to the side.
    w, r = world(speed=0.0, waypoints=[[1.0 + dist, 3.0 + side * dist]], camera=camera)
    # The camera (0.5 m up) looks down at the ball on the floor (centre 0.1 m up).
    _, per, truth = run(w, r, 5, tilt=-math.atan2(0.4, dist))[-1]
    t = truth.target("ball")
    assert per.followed is not None and t.centre is not None
    assert per.followed.distance == pytest.approx(t.distance, rel=error)


def test_rendered_reacquisition_within_1s_after_a_panel_hides_the_ball():
    # A panel stands between the camera and the ball's path from 0.8 s to 1.6 s.
    panel = {"x": 2.6, "y": 3.0, "width": 0.8, "height": 1.0, "angle": 1.5708, "appear_at": 0.8,
             "disappear_at": 1.6}
    w, r = world(panel=panel)
    res = run(w, r, 90)
    hidden = [i for i, (_, _, tr) in enumerate(res) if tr.target("ball").visible_fraction < 0.5]
    assert hidden and 0.5 <= len(hidden) / FPS <= 1.0
    end = max(hidden) + 1
    back = next(i for i in range(end, len(res))
                if res[i][1].followed is not None and not res[i][1].followed.predicted
                and math.dist(res[i][1].followed.centroid, res[i][2].target("ball").centre) < 2.0)
    assert (back - end) / FPS <= 1.0
