"""Bearing and elevation from intrinsics and pan/tilt; the inverse projection."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from core.types import Intrinsics
from vision.geometry import angular_size, bearing_elevation, pixel_of

CAM = Intrinsics.from_fov(640, 480, math.radians(60))


def test_principal_point_looks_along_the_head():
    assert bearing_elevation(CAM.cx, CAM.cy, CAM) == (0.0, 0.0)
    assert bearing_elevation(CAM.cx, CAM.cy, CAM, pan=0.3, tilt=-0.1) == pytest.approx((0.3, -0.1))


def test_signs_left_is_positive_bearing_up_is_positive_elevation():
    b, e = bearing_elevation(0, 0, CAM)  # top-left corner
    assert b > 0 and e > 0
    b, e = bearing_elevation(639, 479, CAM)
    assert b < 0 and e < 0
    # the left image edge (pixel -0.5, its outer border) is half the horizontal field of view away
    assert bearing_elevation(-0.5, CAM.cy, CAM)[0] == pytest.approx(math.radians(30), abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(u=st.floats(-100, 740), v=st.floats(-100, 580), pan=st.floats(-2.5, 2.5), tilt=st.floats(-1.0, 1.0))
def test_pixel_of_inverts_bearing_elevation(u, v, pan, tilt):
    b, e = bearing_elevation(u, v, CAM, pan, tilt)
    back = pixel_of(b, e, CAM, pan, tilt)
    assert back == pytest.approx((u, v), abs=1e-6)


def test_behind_the_camera_has_no_pixel_and_bad_focal_is_named():
    assert pixel_of(math.pi, 0.0, CAM) is None
    bad = Intrinsics(640, 480, 0.0, 500.0, 320.0, 240.0)
    with pytest.raises(ValueError, match="fx=0.0"):
        bearing_elevation(1, 1, bad)


def test_angular_size_of_the_full_width_is_the_fov():
    assert angular_size(640, CAM.fx) == pytest.approx(math.radians(60))
