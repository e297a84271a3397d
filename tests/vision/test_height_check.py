"""A blob of the target's colour at a height the target cannot be at (a box on the floor) is not followed."""

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core.types import Intrinsics
from vision.colour import ColourClassConfig
from vision.config import PerceptionConfig, TargetConfig
from vision.distance import SizeDistanceConfig
from vision.height_check import height_consistent, visible_heights
from vision.pipeline import Pipeline
from vision.types import Rect

SHIRT = ColourClassConfig(name="shirt", space="hsv", centre=[115.0, 210.0, 150.0],
                          lower=[5.0, 70.0, 120.0], upper=[5.0, 45.0, 105.0])  # configs/pwm.yaml's class
CAM = Intrinsics.from_fov(320, 240, math.radians(50))  # configs/pwm.yaml's webcam
LENS = 0.9  # configs/pwm.yaml's camera_mount.height, tilt 0
ROOM = np.random.default_rng(5).integers(90, 140, (240, 320, 3), dtype=np.uint8)
BLUE = tuple(int(v) for v in cv2.cvtColor(np.uint8([[[115, 210, 150]]]), cv2.COLOR_HSV2BGR)[0, 0])


def box_at(lateral: float, rng: float, width: float, z0: float, z1: float) -> Rect:
    """The pixel box of an upright rectangle `width` wide spanning heights z0..z1 at range `rng`, `lateral` right."""
    u0 = CAM.cx + CAM.fx * (lateral - width / 2) / rng
    u1 = CAM.cx + CAM.fx * (lateral + width / 2) / rng
    v0 = CAM.cy - CAM.fy * (z1 - LENS) / rng
    v1 = CAM.cy - CAM.fy * (z0 - LENS) / rng
    return Rect(int(round(u0)), int(round(v0)), int(round(u1 - u0)), int(round(v1 - v0)))


def frame(boxes: list[Rect]) -> np.ndarray:
    img = ROOM.copy()
    for b in boxes:
        img[max(0, b.y):b.y + b.h, max(0, b.x):b.x + b.w] = BLUE
    return img


def pipeline(height: list[float]) -> Pipeline:
    target = TargetConfig(colours=[SHIRT], min_area=150, height=height)
    cfg = PerceptionConfig(target=target, distance=SizeDistanceConfig(size_m=0.45, measure="width"))
    return Pipeline(cfg, CAM, lens_height=LENS, mount_tilt=0.0)


FLOOR_BOX = box_at(0.3, 2.2, 0.4, 0.0, 0.4)  # a 0.4 m box of the shirt's hue on the floor, 2.2 m ahead
SHIRT_BOX = box_at(-0.6, 4.0, 0.45, 0.82, 1.44)  # the shirt of a 1.75 m person (0.47-0.82 of stature)


def follow(p: Pipeline, boxes: list[Rect], frames: int = 30) -> list:
    img = frame(boxes)
    return [p.process(img, i / 20.0, seq=i) for i in range(frames)]


def followed_box(per) -> Rect | None:
    return per.followed.box if per.followed is not None else None


def test_without_a_height_the_floor_box_alone_is_followed():
    out = follow(pipeline([]), [FLOOR_BOX])
    assert out[-1].followed is not None


def test_with_the_shirts_height_a_box_on_the_floor_is_not_followed():
    out = follow(pipeline([0.7, 1.6]), [FLOOR_BOX])
    assert all(p.followed is None for p in out[10:])


def test_the_shirt_is_followed_and_the_larger_floor_box_beside_it_is_not():
    assert FLOOR_BOX.w * FLOOR_BOX.h > SHIRT_BOX.w * SHIRT_BOX.h  # so attention would take it first
    out = follow(pipeline([0.7, 1.6]), [FLOOR_BOX, SHIRT_BOX])
    b = followed_box(out[-1])
    assert b is not None and abs(b.centre[0] - SHIRT_BOX.centre[0]) < 10


def test_a_near_shirt_cut_by_the_frames_top_and_sides_is_still_followed():
    near = box_at(0.0, 0.45, 0.45, 0.82, 1.44)
    assert near.y < 0 and near.x < 0 and near.x + near.w > CAM.width
    out = follow(pipeline([0.7, 1.6]), [near])
    assert out[-1].followed is not None


@settings(max_examples=100, deadline=None)
@given(rng=st.floats(0.5, 8.0), z0=st.floats(0.0, 1.6), dz=st.floats(0.05, 0.6), tilt=st.floats(-0.3, 0.3))
def test_visible_heights_give_back_the_heights_the_rows_were_made_from(rng, z0, dz, tilt):
    z1 = z0 + dz
    top = CAM.cy - CAM.fy * math.tan(math.atan((z1 - LENS) / rng) - tilt)
    bottom = CAM.cy - CAM.fy * math.tan(math.atan((z0 - LENS) / rng) - tilt)
    # a sub-pixel box (Rect is integer): compare against rows rounded the same way
    b = Rect(int(math.floor(top)), int(math.floor(top)), 10, max(1, int(round(bottom - math.floor(top)))))
    low, high = visible_heights(b, rng, CAM, LENS, tilt)
    def row_height(z: float) -> float:
        """Metres of height one image row spans at height z and this range: rng sec^2(elevation) over
        fy sec^2(elevation - tilt), so a row far off the axis near the camera spans more than rng / fy."""
        up = (z - LENS) / rng
        off = math.tan(math.atan(up) - tilt)
        return rng * (1.0 + up * up) / (CAM.fy * (1.0 + off * off))

    top_px, bottom_px = row_height(z1), row_height(z0)  # the top row is floored, the height rounded
    assert high == pytest.approx(z1, abs=1.05 * top_px + 1e-6)
    assert low == pytest.approx(z0, abs=2.1 * bottom_px + 1e-6)
    assert height_consistent(b, rng, CAM, LENS, tilt, (z0, z1), 2.1 * max(top_px, bottom_px))
    assert not height_consistent(b, rng, CAM, LENS, tilt, (z1 + 0.5, z1 + 1.0), 0.1) or b.y <= 0


def test_no_range_means_no_verdict():
    assert height_consistent(FLOOR_BOX, None, CAM, LENS, 0.0, (0.7, 1.6), 0.2)


def test_a_bad_height_key_names_what_was_expected():
    with pytest.raises(ValueError, match="height"):
        TargetConfig(colours=[SHIRT], height=[1.6, 0.7])
