"""The pipeline as a whole: percept contents, multi-target, windows, ego-motion, allocation-free tracked steps."""

import math
import tracemalloc

import numpy as np
import pytest

from bench.sequences import Ball, Occluder, Scene
from tests.vision.conftest import config, orange_class
from vision.config import AttentionConfig, ModelConfig, PerceptionConfig, TargetConfig
from vision.motion import MotionConfig
from vision.pipeline import Pipeline
from vision.window import merge_windows
from vision.types import Rect


def run(p, scene, frames, start=0, **kw):
    out = []
    for i in range(start, start + frames):
        img, truth, pan = scene.frame(i)
        out.append((p.process(img, i / scene.fps, pan=pan, seq=i, **kw), truth))
    return out


def test_percept_fields_for_a_ball_left_of_and_above_centre():
    sc = Scene(320, 240, balls=[Ball(-0.4, -0.2, 2.0)])
    p = Pipeline(config(), sc.intrinsics)
    percepts = run(p, sc, 12)
    per, truth = percepts[-1]
    assert per.frame_seq == 11 and per.timestamp == pytest.approx(11 / 30)
    f = per.followed
    assert f is not None and f.label == "orange" and not f.predicted
    assert f.bearing > 0 and f.elevation > 0  # left is positive bearing, up is positive elevation
    assert f.bearing == pytest.approx(math.atan2(0.4, 2.0), abs=0.01)
    assert f.distance == pytest.approx(truth[0].distance, rel=0.05)
    assert 0.0 < f.confidence <= 1.0 and f.age == pytest.approx(11 / 30 - percepts[0][0].timestamp, abs=1e-9)
    assert f.area == pytest.approx(math.pi * truth[0].radius ** 2, rel=0.1)
    assert {"ego", "detect", "track", "attend", "estimate", "total"} <= set(per.stage_times)
    assert per.search_window is not None and per.search_window.w < 320


def test_several_targets_get_distinct_ids_and_attention_picks_by_criterion():
    sc = Scene(320, 240, balls=[Ball(-0.6, 0, 3.0), Ball(0.0, 0, 1.5), Ball(0.6, 0, 3.0)])
    p = Pipeline(config(attention=AttentionConfig(criterion="largest", persistence=0.1)), sc.intrinsics)
    per, truth = run(p, sc, 10)[-1]
    assert len(per.targets) == 3 and len({t.id for t in per.targets}) == 3
    near = min(truth, key=lambda t: t.distance)
    assert math.dist(per.followed.centroid, near.centre) < 2.0


def test_persistence_interval_hides_a_new_target_at_first():
    sc = Scene(320, 240, balls=[Ball(0, 0, 2.0)])
    p = Pipeline(config(attention=AttentionConfig(persistence=0.2)), sc.intrinsics)
    seen = [bool(per.targets) for per, _ in run(p, sc, 10)]
    assert seen[:6] == [False] * 6 and all(seen[7:])


def test_tracked_steps_search_windows_and_full_scans_find_newcomers():
    sc = Scene(320, 240, balls=[Ball(-0.5, 0, 2.0)])
    p = Pipeline(config(acquire_every=10, attention=AttentionConfig(persistence=0.0)), sc.intrinsics)
    run(p, sc, 3)
    sc.balls.append(Ball(0.5, 0, 2.0))  # appears outside the first ball's window
    counts = [len(per.targets) for per, _ in run(p, sc, 10, start=3)]
    assert counts[:6] == [1] * 6  # frames 3..8 are tracked steps: only the window is searched
    assert counts[-1] == 2  # frame 10 is a full scan


@pytest.mark.parametrize("deg", [4, 6])
@pytest.mark.parametrize("tracker", ["predictive", "kalman", "mosse"])
def test_camera_pan_shifts_the_predictions(tracker, deg):
    # The camera turns 4 or 6 degrees a frame (22 or 29 px at 320 wide): a window left where the
    # ball (28 px across) was would cut it or miss it; shifted by the reported pan, every frame
    # finds it whole in its window.
    sc = Scene(320, 240, balls=[Ball(-0.3, 0, 2.0)], pan_rate=math.radians(deg) * 30)
    p = Pipeline(config(tracker=tracker, acquire_every=1000, attention=AttentionConfig(persistence=0.0)),
                 sc.intrinsics)
    results = run(p, sc, 5)  # at 6 degrees a frame the ball is near the right edge by then
    ids = {per.followed_id for per, _ in results}
    assert ids == {1}
    for per, truth in results:
        assert not per.followed.predicted
        assert math.dist(per.followed.centroid, truth[0].centre) < 1.0


def test_without_the_pan_the_windows_lose_the_target():
    # The 6 degree turn not reported: proves the test above depends on the shift. (At 4 degrees the
    # ball is still cut by its stale window, and a cut blob is measured again in a grown window.)
    # The ego-motion test would measure the shift itself (the test below): off here. So is the followed
    # target's appearance model, whose own search finds a 29 px jump: this is about the colour windows.
    sc = Scene(320, 240, balls=[Ball(-0.3, 0, 2.0)], pan_rate=math.radians(6) * 30)
    p = Pipeline(config(acquire_every=1000, attention=AttentionConfig(persistence=0.0),
                        motion=MotionConfig(enabled=False), model=ModelConfig(enabled=False)), sc.intrinsics)
    predicted = []
    for i in range(5):
        img, _, _ = sc.frame(i)
        per = p.process(img, i / 30, pan=0.0)
        predicted.append(per.followed is None or per.followed.predicted)
    assert any(predicted[1:])


def test_frames_taken_while_moving_are_flagged_and_can_be_dropped():
    sc = Scene(320, 240, balls=[Ball(0, 0, 2.0)])
    p = Pipeline(config(drop_moving_frames=True, attention=AttentionConfig(persistence=0.0)), sc.intrinsics)
    run(p, sc, 3)
    img, _, _ = sc.frame(3)
    per = p.process(img, 0.1, camera_moving=True)
    assert per.ego_motion and per.followed.predicted


def test_init_box_learns_the_colour_and_tracks_without_configured_colours():
    # The appearance model off: --init learns a threshold colour class, and blobs of it carry the target.
    sc = Scene(320, 240, balls=[Ball(-0.5, 0, 2.0, vx=0.3), Ball(0.5, 0, 2.0, colour=(200, 60, 30))])
    img, truth, _ = sc.frame(0)
    (u, v), r = truth[0].centre, truth[0].radius
    p = Pipeline(PerceptionConfig(target=TargetConfig(), model=ModelConfig(enabled=False)), sc.intrinsics)
    tid = p.start(img, Rect(int(u - r), int(v - r), int(2 * r + 1), int(2 * r + 1)), 0.0)
    for per, tr in run(p, sc, 15, start=1):
        assert per.followed_id == tid
        assert math.dist(per.followed.centroid, tr[0].centre) < 2.0
        assert len(per.targets) == 1  # the blue ball is not the learnt colour


def test_init_box_starts_the_appearance_model_which_carries_the_target_alone():
    # The default: the model learnt from the box and its ring carries the target; no colour class is
    # learnt, so nothing else in the frame becomes a track. The correlation peak lags a ball moving over
    # a still background a little: within an eighth of its 28 px diameter.
    sc = Scene(320, 240, balls=[Ball(-0.5, 0, 2.0, vx=0.3), Ball(0.5, 0, 2.0, colour=(200, 60, 30))])
    img, truth, _ = sc.frame(0)
    (u, v), r = truth[0].centre, truth[0].radius
    p = Pipeline(PerceptionConfig(target=TargetConfig()), sc.intrinsics)
    tid = p.start(img, Rect(int(u - r), int(v - r), int(2 * r + 1), int(2 * r + 1)), 0.0)
    assert p.model is not None and p.colour_share is not None and p.colour_share < 0.05
    for per, tr in run(p, sc, 30, start=1):
        assert per.followed_id == tid and not per.followed.predicted
        assert math.dist(per.followed.centroid, tr[0].centre) < 3.5
        b = per.followed.box
        assert abs(b.w - 2 * r) <= 4 and abs(b.h - 2 * r) <= 4  # the model's scale, not a blob's
        assert len(per.targets) == 1


def test_with_colour_classes_the_followed_box_is_the_models_aligned_to_the_blob():
    # Issue 11 item 3 in the live pipeline too: the followed target's own blob re-centres the model, and
    # the box reported is the model's there (its scale, moved at most one step a frame towards the blob's
    # size), never the blob's bounds. A ball approaching fast grows faster than one scale step a frame.
    sc = Scene(320, 240, balls=[Ball(0.0, 0.0, 2.4, vz=-1.2)])
    p = Pipeline(config(), sc.intrinsics)
    checked = 0
    for i in range(40):
        per, tr = run(p, sc, 1, start=i)[0]
        f = per.followed
        if f is None or p.model is None or f.predicted:
            continue
        assert f.box == p.model.box
        assert math.dist(f.centroid, tr[0].centre) < 2.0
        assert abs(f.box.w - 2 * tr[0].radius) <= 0.2 * 2 * tr[0].radius  # it keeps up with the approach
        checked += 1
    assert checked >= 30


def test_tracked_steps_allocate_no_full_frame_buffers():
    sc = Scene(640, 480, balls=[Ball(-0.3, 0, 2.0, vx=0.2)])
    frames = [sc.frame(i)[0] for i in range(12)]
    for tracker in ("kalman", "mosse", "predictive"):
        # (the colour-blob trackers; the appearance model's own bound is the test below)
        p = Pipeline(config(tracker=tracker, acquire_every=1000, model=ModelConfig(enabled=False)), sc.intrinsics)
        for i in range(4):
            p.process(frames[i], i / 30)
        tracemalloc.start()
        base, _ = tracemalloc.get_traced_memory()
        for i in range(4, 12):
            per = p.process(frames[i], i / 30)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert per.followed is not None and not per.followed.predicted
        # Any full-frame buffer (a grey image, a mask) is at least 307200 B; windows and patches are far less.
        assert peak - base < 640 * 480, (tracker, peak - base)


def _model_step_peak(width: int, height: int) -> tuple[int, float]:
    """Peak traced bytes over tracked steps with the appearance model, and the median step time (s)."""
    fx = 160 / math.tan(math.radians(30))  # a 60 degree lens at 320 px: the ball has the same pixel size
    sc = Scene(width, height, balls=[Ball(-0.1, 0, 2.0, vx=0.2)], hfov=2 * math.atan(width / 2 / fx))
    frames = [sc.frame(i)[0] for i in range(14)]
    _, truth, _ = sc.frame(0)
    (u, v), r = truth[0].centre, truth[0].radius
    p = Pipeline(PerceptionConfig(target=TargetConfig()), sc.intrinsics)
    p.start(frames[0], Rect(int(u - r), int(v - r), int(2 * r + 1), int(2 * r + 1)), 0.0)
    for i in range(1, 6):
        p.process(frames[i], i / 30)
    tracemalloc.start()
    base, _ = tracemalloc.get_traced_memory()
    for i in range(6, 14):
        per = p.process(frames[i], i / 30)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert per.followed is not None and not per.followed.predicted
    return peak - base, float(np.median([per.stage_times["total"]]))


def test_the_model_step_costs_the_same_memory_at_any_image_size():
    # The same ball, the same size in pixels (the field of view widens with the image), in a 320x240 and
    # a 1280x960 frame: the model works on a fixed-size window, so its step allocates the same.
    small, _ = _model_step_peak(320, 240)
    big, _ = _model_step_peak(1280, 960)
    assert big < 1.25 * small + 16384, (small, big)
    assert big < 1280 * 960  # far below one grey full frame


def test_bad_image_is_named():
    p = Pipeline(config(), Scene().intrinsics)
    with pytest.raises(ValueError, match="BGR"):
        p.process(np.zeros((240, 320), np.uint8), 0.0)


def test_merge_windows_joins_overlaps_only():
    out = merge_windows([Rect(0, 0, 10, 10), Rect(5, 5, 10, 10), Rect(50, 50, 5, 5)])
    assert sorted(out, key=lambda r: r.x) == [Rect(0, 0, 15, 15), Rect(50, 50, 5, 5)]


def _uncovered_whole(peak_memory, monkeypatch):
    import vision.pipeline as vp
    monkeypatch.setattr(vp, "_PEAK_MEMORY", peak_memory)
    # A still ball mostly covered for 0.3 s (only a sliver of it shows), then all of it at once.
    sc = Scene(320, 240, balls=[Ball(0.0, 0.0, 2.0)])
    (u, v), r = sc.frame(0)[1][0].centre, sc.frame(0)[1][0].radius
    sc.occluders.append(Occluder((int(u - r) - 2, 0, int(1.6 * r) + 2, 240), 1.0, 1.3))
    p = Pipeline(config(target=TargetConfig(colours=[orange_class()], min_area=8),
                        attention=AttentionConfig(persistence=0.0)), sc.intrinsics)
    return run(p, sc, 50)


def test_a_target_seen_whole_again_after_a_sliver_is_not_taken_for_a_merge(monkeypatch):
    results = _uncovered_whole(1.0, monkeypatch)
    assert {per.followed_id for per, _ in results} == {1}
    covered = [i for i, (per, _) in enumerate(results) if 1.0 <= per.timestamp < 1.3]
    assert results[covered[-1]][0].followed.area < 0.4 * results[0][0].followed.area  # only a sliver was seen
    for per, truth in results[covered[-1] + 3:]:  # the filter settles from the sliver's centroid
        assert not per.followed.predicted and math.dist(per.followed.centroid, truth[0].centre) < 2.0


def test_without_the_peak_area_the_whole_target_would_look_merged(monkeypatch):
    # Control for the test above: forgetting the peak at once leaves the sliver's area as the reference.
    results = _uncovered_whole(1e-6, monkeypatch)
    covered = [i for i, (per, _) in enumerate(results) if 1.0 <= per.timestamp < 1.3]
    errs = [math.dist(per.followed.centroid, truth[0].centre) for per, truth in results[covered[-1] + 2:]]
    assert min(errs) > 5.0  # coasting at the sliver's centroid


def _disc_with_tail():
    img = np.full((240, 320, 3), 120, np.uint8)
    import cv2
    cv2.circle(img, (100, 100), 15, (20, 110, 235), -1)
    cv2.rectangle(img, (112, 98), (200, 102), (20, 110, 235), -1)
    return img


def test_a_blob_cut_by_its_window_is_measured_whole_even_when_the_whole_fails_the_shape_test():
    # In the window the disc and a stub of its tail look round; the whole (disc and long tail) does
    # not. The trackers must still see the whole blob (to judge it by size), not nothing or the stub.
    p = Pipeline(config(target=TargetConfig(colours=[orange_class()], shape="round")), Scene().intrinsics)
    img = _disc_with_tail()
    win = Rect(80, 80, 42, 42)
    (stub,) = p.detector.detect(img, win)
    assert stub.box.x + stub.box.w == win.x + win.w  # cut by the window's right edge
    assert p.detector.detect(img, None) == []  # the whole is not round
    (whole,) = p._detect_windows(img, [win])
    assert whole.box.x + whole.box.w == 201 and whole.area > 1.3 * stub.area


def test_a_ball_met_at_the_frames_edge_is_taken_up_whole_as_it_comes_into_view():
    # sim world 4 of `robot scenarios --seed 1`: the track was born on the sliver of a ball at the right
    # edge; the whole ball, in view a moment later, was five times the sliver's area, read as a merge, and
    # the track coasted beside it for 3 s.
    import math as _m

    import cv2 as _cv2

    from core.types import Intrinsics
    from tests.vision.test_acquire import _red_ball_class
    from vision.config import PerceptionConfig, TargetConfig
    from vision.distance import SizeDistanceConfig
    from vision.pipeline import Pipeline

    cam = Intrinsics.from_fov(320, 240, _m.radians(60))
    cfg = PerceptionConfig(target=TargetConfig(colours=[_red_ball_class()], shape="round", min_area=12),
                           distance=SizeDistanceConfig(size_m=0.2, measure="diameter"))
    pipe = Pipeline(cfg, cam)
    x = 330.0
    for i in range(40):
        img = np.full((240, 320, 3), 120, np.uint8)
        if i >= 8:
            x = max(250.0, x - 8.0)  # slides into view, then stays
        _cv2.circle(img, (int(x), 120), 24, (30, 30, 200), -1)
        p = pipe.process(img, i * 0.05)
    f = p.followed
    assert f is not None and not f.predicted
    assert abs(f.centroid[0] - 250) < 3 and f.box.w > 40
