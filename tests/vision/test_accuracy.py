"""Accuracy on rendered sequences with ground truth (issue 5 point 9), at 320x240.

Synthetic sequences (bench/sequences.py): exact sub-pixel discs at the size a
sphere has at its range. The same claims on the simulated world's renderer
are in test_accuracy_world.py.
"""

import math

import numpy as np
import pytest

from bench.sequences import NEAR_ORANGE, Ball, Occluder, Scene
from tests.vision.conftest import config
from vision.config import AttentionConfig, PerceptionConfig
from vision.types import Rect
from vision.pipeline import Pipeline

TRACKERS = ["predictive", "kalman", "mosse"]


def run(scene, frames, **cfg):
    p = Pipeline(config(**cfg), scene.intrinsics)
    out = []
    for i in range(frames):
        img, truth, pan = scene.frame(i)
        out.append((i / scene.fps, p.process(img, i / scene.fps, pan=pan, seq=i), truth))
    return out


@pytest.mark.parametrize("tracker", TRACKERS)
def test_median_centroid_error_within_2px_with_lighting_drift_and_panning(tracker):
    sc = Scene(320, 240, balls=[Ball(-0.5, -0.1, 2.5, vx=0.4, vy=0.05)], light_drift=0.2,
               pan_rate=math.radians(6))
    errs = [math.dist(per.followed.centroid, tr[0].centre) for _, per, tr in run(sc, 60, tracker=tracker)
            if per.followed is not None]
    assert len(errs) >= 50
    assert np.median(errs) <= 2.0


@pytest.mark.parametrize("z,x", [(0.5, 0.0), (0.5, 0.06), (1.0, 0.0), (1.0, 0.25), (2.0, 0.0), (2.0, 0.7),
                                 (3.0, 0.0), (3.0, 1.0), (4.0, 0.0), (4.0, 1.4)])
def test_distance_within_5_percent_from_half_a_metre_to_4m(z, x):
    # Off-axis cases put the ball about 20 degrees right of the optical axis (fully in view).
    sc = Scene(320, 240, balls=[Ball(x, 0.05 * z, z)])
    _, per, truth = run(sc, 8, attention=AttentionConfig(persistence=0.0))[-1]
    assert per.followed.distance == pytest.approx(truth[0].distance, rel=0.05)


@pytest.mark.parametrize("tracker", TRACKERS)
@pytest.mark.parametrize("hidden", [0.5, 1.0])
def test_reacquired_within_1s_after_an_occlusion(tracker, hidden):
    # A bar covers the ball's path; the ball is behind it for `hidden` seconds (seed 003's R4).
    speed = 0.4  # m/s at 2.5 m: ~44 px/s
    sc = Scene(320, 240, balls=[Ball(-0.9, 0.0, 2.5, vx=speed)])
    fx = sc.fx
    width_px = int(speed * hidden * fx / 2.5)
    r = fx * 0.1 / 2.5
    x0 = int(sc.cx - width_px / 2)
    sc.occluders.append(Occluder((x0 - int(r), 0, width_px + 2 * int(r), 240), 0.0, 99.0))
    results = run(sc, 150, tracker=tracker)
    vis = [tr[0].visible for _, _, tr in results]
    end = next(i for i in range(1, len(vis)) if vis[i] and not vis[i - 1])  # first frame wholly out again
    start = vis.index(False)
    assert (end - start) / 30 >= hidden  # partly or wholly behind the bar for at least `hidden`
    back = next(i for i in range(end, len(results))
                if results[i][1].followed is not None and not results[i][1].followed.predicted
                and math.dist(results[i][1].followed.centroid, results[i][2][0].centre) < 2.0)
    assert (back - end) / 30 <= 1.0


@pytest.mark.parametrize("tracker", TRACKERS)
def test_near_colour_distractor_is_never_taken(tracker):
    sc = Scene(320, 240, balls=[Ball(-0.6, 0.0, 2.5, vx=0.3, name="target"),
                                Ball(0.6, 0.45, 2.3, vx=-0.3, colour=NEAR_ORANGE, name="decoy")])
    for _, per, truth in run(sc, 90, tracker=tracker):
        tgt = next(t for t in truth if t.name == "target")
        assert len(per.targets) <= 1
        if per.followed is not None and not per.followed.predicted:
            assert math.dist(per.followed.centroid, tgt.centre) < 3.0


@pytest.mark.parametrize("tracker", ["kalman", "mosse"])
def test_identity_kept_past_a_same_colour_distractor_crossing(tracker):
    # The followed ball passes in front of an identical one moving the other way.
    sc = Scene(320, 240, balls=[Ball(-0.8, 0.0, 2.5, vx=0.6, name="target"),
                                Ball(0.8, 0.05, 2.6, vx=-0.6, name="twin")])
    results = run(sc, 90, tracker=tracker)
    followed = {per.followed_id for _, per, _ in results if per.followed_id is not None}
    assert len(followed) == 1
    for _, per, truth in results[60:]:  # well after the crossing (frames 38-52)
        tgt = next(t for t in truth if t.name == "target")
        assert math.dist(per.followed.centroid, tgt.centre) < 2.0


@pytest.mark.parametrize("width_m", [0.35, 0.5])
def test_model_reports_lost_while_the_ball_is_wholly_behind_a_bar_and_relocks_when_it_is_out(width_m):
    """`robot track --init` (the appearance model alone, no colour class): while the ball is wholly
    hidden the followed row's confidence is below `perception.model.lost` (issue 11 item 4: below it
    the target is lost); once the ball is out again the model finds it and is right. The bar's edge,
    left behind as the ball slides under it, must not become the target."""
    speed = 0.4  # m/s at 2.5 m
    sc = Scene(320, 240, balls=[Ball(-0.9, 0.0, 2.5, vx=speed)])
    bar = int(width_m * sc.fx / 2.5)
    x0 = int(sc.cx - bar / 2)
    sc.occluders.append(Occluder((x0, 0, bar, 240), 0.0, 99.0))
    cfg = PerceptionConfig()
    img0, truth0, _ = sc.frame(0)
    (u, v), r = truth0[0].centre, truth0[0].radius
    p = Pipeline(cfg, sc.intrinsics)
    p.start(img0, Rect(int(round(u - r)), int(round(v - r)), int(round(2 * r + 1)), int(round(2 * r + 1))), 0.0)
    hidden, out_again = [], []
    for i in range(1, 150):
        img, truth, _ = sc.frame(i)
        per = p.process(img, i / sc.fps, seq=i)
        (u, v), r = truth[0].centre, truth[0].radius
        f = per.followed
        trusted = f is not None and not f.predicted and f.confidence >= cfg.model.lost
        if x0 <= u - r and u + r <= x0 + bar:
            hidden.append(trusted)
        elif u - r > x0 + bar:  # wholly out on the far side
            box = Rect(int(round(u - r)), int(round(v - r)), int(round(2 * r + 1)), int(round(2 * r + 1)))
            out_again.append(trusted and f.box.iou(box) >= 0.5)
    assert len(hidden) >= 5 and not any(hidden)
    assert len(out_again) >= 30 and all(out_again[5:])


def test_model_keeps_a_one_coloured_ball_through_lighting_drift():
    """`robot track --init` on a uniformly orange ball under +-25 % light: its colour crosses histogram
    bins within frames; the confidence's colour score still credits it (a colour next to one the ball
    showed counts half), so the target is never reported lost and the box stays on it."""
    sc = Scene(320, 240, balls=[Ball(-0.5, 0.1, 2.0, vx=0.3)], light_drift=0.25)
    cfg = PerceptionConfig()
    img0, truth0, _ = sc.frame(0)

    def box(tr):
        (u, v), r = tr.centre, tr.radius
        return Rect(int(round(u - r)), int(round(v - r)), int(round(2 * r + 1)), int(round(2 * r + 1)))

    p = Pipeline(cfg, sc.intrinsics)
    p.start(img0, box(truth0[0]), 0.0)
    for i in range(1, 90):
        img, truth, _ = sc.frame(i)
        f = p.process(img, i / sc.fps, seq=i).followed
        assert f is not None and not f.predicted and f.confidence >= cfg.model.lost, i
        assert f.box.iou(box(truth[0])) >= 0.5, i
