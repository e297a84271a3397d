"""A shirt whose hue the camera's white balance moves stays tracked; the drift is bounded and settles back."""

import cv2
import numpy as np
from hypothesis import given, settings, strategies as st

from core.types import Intrinsics
from vision.colour import ColourClassConfig
from vision.config import PerceptionConfig, TargetConfig
from vision.hue_follow import HueFollowConfig, HueFollower
from vision.pipeline import Pipeline
from vision.types import Rect

SHIRT = ColourClassConfig(name="shirt", space="hsv", centre=[115.0, 210.0, 150.0],
                          lower=[5.0, 70.0, 120.0], upper=[5.0, 45.0, 105.0])  # configs/pwm.yaml's class
CAM = Intrinsics(fx=343.0, fy=343.0, cx=160.0, cy=120.0, width=320, height=240)


ROOM = np.random.default_rng(3).integers(90, 140, (240, 320, 3), dtype=np.uint8)  # a grey, textured room


def frame(hue: float, i: int) -> np.ndarray:
    """The room and a 90 x 110 px shirt of `hue` (OpenCV 0-179) swaying sideways."""
    img = ROOM.copy()
    patch = np.zeros((110, 90, 3), np.uint8)
    patch[:] = (int(round(hue)), 210, 150)
    patch = cv2.cvtColor(patch, cv2.COLOR_HSV2BGR)
    x = 100 + int(round(10 * np.sin(i / 10.0)))
    img[70:180, x:x + 90] = patch
    img[100:110, x + 20:x + 70] = (230, 230, 230)  # a print on the shirt, for the appearance model
    return img


def run(follow: HueFollowConfig, hues: list[float]) -> list:
    p = Pipeline(PerceptionConfig(target=TargetConfig(colours=[SHIRT], min_area=150, hue_follow=follow)), CAM)
    return [p.process(frame(h, i), i / 20.0, seq=i) for i, h in enumerate(hues)]


def _drift(frames: int = 160) -> list[float]:
    # 40 frames at the configured hue, then down by 8 (115 -> 107: pwm world 13 read 109 up close)
    return [115.0] * 40 + [115.0 - 8.0 * min(1.0, k / 80.0) for k in range(frames - 40)]


def test_a_shirt_drifting_out_of_the_class_hue_is_lost_without_hue_follow():
    out = run(HueFollowConfig(max_drift=0.0), _drift())
    assert out[39].followed is not None
    assert out[-1].followed is None or out[-1].followed.predicted


def test_with_hue_follow_the_drifting_shirt_stays_followed_as_the_same_target():
    out = run(HueFollowConfig(max_drift=8.0), _drift())
    first = out[39].followed_id
    assert first is not None
    assert all(p.followed_id == first and p.followed is not None for p in out[40:])
    assert sum(not p.followed.predicted for p in out[40:]) >= 0.9 * len(out[40:])


def test_a_hue_beyond_the_bound_is_not_followed():
    # 115 -> 100 is past an 8-hue bound (plus the class's 5): the class does not follow it there
    hues = [115.0] * 40 + [115.0 - 15.0 * min(1.0, k / 80.0) for k in range(120)]
    out = run(HueFollowConfig(max_drift=8.0), hues)
    assert out[-1].followed is None or out[-1].followed.predicted


def _box_image(hue: float) -> np.ndarray:
    img = np.full((40, 40, 3), 120, np.uint8)
    patch = np.zeros((20, 20, 3), np.uint8)
    patch[:] = (int(round(hue)), 210, 150)
    img[10:30, 10:30] = cv2.cvtColor(patch, cv2.COLOR_HSV2BGR)
    return img


def test_the_shift_settles_back_to_the_configured_centre_when_the_target_is_not_tracked():
    f = HueFollower([SHIRT], HueFollowConfig(max_drift=6.0, rate=0.2, settle=0.1))
    img = _box_image(110.0)
    for _ in range(60):
        f.update(img, Rect(10, 10, 20, 20))
    assert -6.0 <= f.shift["shirt"] < -4.0
    assert f.classes()[0].centre[0] < 111.0
    for _ in range(100):
        f.update(img, None)
    assert abs(f.shift["shirt"]) < 0.1 and f.classes()[0].centre[0] == 115.0


@settings(max_examples=60, deadline=None)
@given(hue=st.integers(0, 179), drift=st.floats(0.5, 30.0), frames=st.integers(1, 40))
def test_the_shift_never_exceeds_the_bound(hue, drift, frames):
    f = HueFollower([SHIRT], HueFollowConfig(max_drift=drift, rate=0.5))
    img = _box_image(float(hue))
    for _ in range(frames):
        f.update(img, Rect(10, 10, 20, 20))
    assert abs(f.shift["shirt"]) <= drift + 1e-9
    c = f.classes()[0].centre[0]
    assert 0.0 <= c < 180.0
