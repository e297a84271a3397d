"""Frame differencing, motion blobs, ego-motion rejection and colour search on moving pixels."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from core.errors import ConfigError
from core.schema import load
from vision.blobs import BlobFilterConfig, ColourBlobDetector
from vision.colour import ColourClassConfig
from vision.motion import MotionConfig, MotionDetector, merge_rects, moving_colour_blobs
from vision.types import Rect

RED = ColourClassConfig("red", "rgb", [210.0, 30.0, 30.0], [40.0] * 3, [40.0] * 3)


def _texture(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 256, (30, 40, 3), dtype=np.uint8)
    return cv2.resize(small, (320, 240), interpolation=cv2.INTER_NEAREST)  # 8 px checks of random colour


def _scene(red_x: int, green_x: int, noise: float, rng) -> np.ndarray:
    img = np.full((240, 320, 3), (90, 90, 90), np.float64)
    cv2.rectangle(img, (red_x, 40), (red_x + 29, 69), (30, 30, 210), -1)  # the red target
    cv2.rectangle(img, (green_x, 150), (green_x + 29, 179), (30, 200, 30), -1)  # a green mover
    cv2.rectangle(img, (250, 150), (279, 179), (30, 30, 210), -1)  # a red thing that never moves
    return np.clip(img + rng.normal(0, noise, img.shape), 0, 255).astype(np.uint8)


def test_first_frame_is_still_then_a_mover_makes_a_blob_where_it_was_and_is():
    rng = np.random.default_rng(0)
    md = MotionDetector()
    first = md.update(_scene(50, 100, 4, rng))
    assert first.blobs == () and first.moved_fraction == 0.0 and not first.ego_motion
    r = md.update(_scene(60, 100, 4, rng))  # red moved 10 px right; sensor noise stays under the tolerance
    # a uniform square differs only at its trailing (x 50..59) and leading (x 80..89) strips (seed 000's blobs)
    trail, lead = sorted(r.blobs, key=lambda b: b.box.x)
    assert 47 <= trail.box.x <= 51 and 58 <= trail.box.x + trail.box.w - 1 <= 62
    assert 78 <= lead.box.x <= 81 and 88 <= lead.box.x + lead.box.w - 1 <= 92
    assert 37 <= lead.box.y <= 41 and lead.box.h == pytest.approx(30, abs=4)
    assert 0 < r.moved_fraction < 0.02 and not r.ego_motion
    assert r.mask.shape == (240, 320) and r.mask[55, 52] == 255 and r.mask[200, 10] == 0


def test_per_channel_tolerance():
    base = np.full((60, 80, 3), 100, np.uint8)
    md = MotionDetector(MotionConfig(tolerance=[10.0, 50.0, 10.0]))
    md.update(base)
    g = base.copy()
    g[10:30, 10:30, 1] += 40  # green changed by 40: inside its 50 tolerance
    assert md.update(g).blobs == ()
    b = g.copy()
    b[10:30, 10:30, 0] += 20  # blue changed by 20: over its 10
    (blob,) = md.update(b).blobs
    assert blob.area >= 400


def test_a_turning_camera_is_ego_motion_and_a_window_does_not_fool_the_share():
    tex = _texture()
    md = MotionDetector(MotionConfig(ego_fraction=0.3))
    md.update(tex)
    shifted = np.roll(tex, 9, axis=1)  # the whole view slid sideways: the camera panned
    r = md.update(shifted)
    assert r.ego_motion and r.moved_fraction > 0.5
    # a small window around one mover: the share is still taken over the whole frame
    md2 = MotionDetector()
    md2.update(tex)
    moved = tex.copy()
    moved[100:140, 100:140] = 255 - moved[100:140, 100:140]
    r2 = md2.update(moved, Rect(95, 95, 50, 50))
    assert not r2.ego_motion and r2.moved_fraction < 0.05
    assert len(r2.blobs) == 1 and r2.blobs[0].box.x >= 95
    assert r2.mask[:, :95].max() == 0  # nothing marked outside the window


def test_colour_search_only_on_moving_pixels_and_never_on_ego_frames():
    rng = np.random.default_rng(1)
    md = MotionDetector()
    det = ColourBlobDetector([RED], blobs=BlobFilterConfig(min_area=30))
    md.update(_scene(50, 100, 3, rng))
    frame = _scene(62, 112, 3, rng)
    motion = md.update(frame)
    assert len(motion.blobs) == 4  # leading and trailing edges of the red target and of the green mover
    assert len(det.detect(frame)) == 2  # colour alone: the red target and the static red thing
    (hit,) = moving_colour_blobs(det, frame, motion)
    assert hit.label == "red" and hit.box == Rect(62, 40, 30, 30)  # the whole target, not a strip
    assert moving_colour_blobs(det, frame, motion, window=Rect(200, 100, 120, 140)) == []
    ego = md.update(np.roll(frame, 15, axis=0) // 3)  # the view jumped (and dimmed): nearly every pixel changed
    assert ego.ego_motion and moving_colour_blobs(det, frame, ego) == []


def test_merge_rects_unions_overlaps_only():
    out = merge_rects([Rect(0, 0, 10, 10), Rect(5, 5, 10, 10), Rect(30, 30, 5, 5), Rect(14, 14, 20, 2), Rect(0, 0, 0, 5)])
    assert sorted(out, key=lambda r: r.x) == [Rect(0, 0, 34, 16), Rect(30, 30, 5, 5)]


def test_bad_motion_config_and_image_are_named():
    with pytest.raises(ConfigError, match="tolerance: 2 numbers, expected 3"):
        load(MotionConfig, {"tolerance": [1, 2]})
    with pytest.raises(ConfigError, match="ego_fraction"):
        load(MotionConfig, {"ego_fraction": 0})
    assert load(MotionConfig, {"blobs": {"min_area": 5}}).blobs.min_area == 5
    with pytest.raises(ValueError, match="BGR uint8"):
        MotionDetector().update(np.zeros((10, 10), np.uint8))


def test_reset_and_size_change_restart_without_false_motion():
    md = MotionDetector()
    md.update(_texture(0))
    md.reset()
    assert md.update(_texture(1)).blobs == ()
    assert md.update(cv2.resize(_texture(2), (160, 120))).blobs == ()  # a new resolution: start over


def test_no_full_frame_allocations_after_warm_up():
    import tracemalloc

    rng = np.random.default_rng(2)
    frames = [_scene(50 + 5 * i, 100 + 5 * i, 3, rng) for i in range(4)]
    md = MotionDetector()
    det = ColourBlobDetector([RED])
    for f in frames[:2]:
        moving_colour_blobs(det, f, md.update(f))
        md.update(f, Rect(50, 50, 100, 100))
    tracemalloc.start()
    base, _ = tracemalloc.get_traced_memory()
    for f in frames[2:]:
        moving_colour_blobs(det, f, md.update(f))
        md.update(f, Rect(50, 50, 100, 100))
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak - base < 320 * 240  # a full-frame mask alone would be 76800 B
