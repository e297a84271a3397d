"""RealSense: the missing-extra error and the pure frame conversions (no hardware here)."""

from __future__ import annotations

import sys
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, strategies as st
from hypothesis.extra.numpy import arrays

from drivers.camera import CameraUnavailable, RealSenseCamera, RealSenseConfig
from drivers.camera.realsense import colour_to_bgr, depth_to_metres, intrinsics_from_rs
from core.clock import SimClock
from core.errors import DeviceError


def test_missing_pyrealsense2_says_how_to_install_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # what Python does when the package is absent
    cam = RealSenseCamera(RealSenseConfig(), SimClock())  # constructing needs no library
    assert cam.has_depth and cam.latest() is None
    with pytest.raises(CameraUnavailable) as e:
        cam.open()
    assert "pip install -e '.[realsense]'" in str(e.value)
    assert isinstance(e.value, DeviceError) and isinstance(e.value, ImportError)
    cam.close()  # never opened: close is still safe


def test_before_open_intrinsics_come_from_the_fallback_fov():
    cam = RealSenseCamera(RealSenseConfig(width=640, height=480, hfov_deg=69.0), SimClock())
    assert cam.intrinsics.width == 640 and cam.intrinsics.hfov == pytest.approx(np.radians(69.0))


def test_depth_units_become_metres_and_zero_stays_unknown():
    raw = np.array([[0, 1000], [65535, 1]], np.uint16)
    m = depth_to_metres(raw, 0.001)
    assert m.dtype == np.float32
    assert m.ravel().tolist() == pytest.approx([0.0, 1.0, 65.535, 0.001], rel=1e-6)


@given(arrays(np.uint16, st.tuples(st.integers(1, 6), st.integers(1, 6))),
       st.floats(min_value=1e-5, max_value=0.01))
def test_depth_conversion_is_monotonic_and_keeps_the_shape(raw, scale):
    m = depth_to_metres(raw, scale)
    assert m.shape == raw.shape and np.all((m == 0) == (raw == 0))
    order = np.argsort(raw, axis=None, kind="stable")
    assert np.all(np.diff(m.ravel()[order]) >= 0)
    assert np.allclose(m, raw.astype(np.float64) * scale, rtol=1e-6)


def test_depth_conversion_refuses_bad_input():
    with pytest.raises(ValueError, match="H x W"):
        depth_to_metres(np.zeros((2, 2, 1), np.uint16), 0.001)
    with pytest.raises(ValueError, match="scale"):
        depth_to_metres(np.zeros((2, 2), np.uint16), 0.0)


def test_colour_formats_become_bgr():
    rgb = np.zeros((2, 3, 3), np.uint8)
    rgb[..., 0] = 200  # red in RGB order
    bgr = colour_to_bgr(rgb, "rgb8")
    assert bgr[0, 0].tolist() == [0, 0, 200]
    same = colour_to_bgr(bgr, "bgr8")
    assert same.tolist() == bgr.tolist() and same is not bgr  # a copy: the library recycles its buffers
    rgba = np.dstack([rgb, np.full((2, 3), 255, np.uint8)])
    assert colour_to_bgr(rgba, "rgba8")[0, 0].tolist() == [0, 0, 200]
    grey = colour_to_bgr(np.full((2, 3), 77, np.uint8), "y8")
    assert grey.shape == (2, 3, 3) and grey.max() == 77
    # YUYV: Y0 U Y1 V per two pixels; mid-grey with neutral chroma stays mid-grey.
    yuyv = np.full((2, 4 * 2), 128, np.uint8)
    out = colour_to_bgr(yuyv, "yuyv")
    assert out.shape == (2, 4, 3) and np.all(np.abs(out.astype(int) - 128) <= 2)
    with pytest.raises(ValueError, match="unsupported"):
        colour_to_bgr(rgb, "mjpeg")


def test_intrinsics_from_the_camera_calibration():
    intr = SimpleNamespace(width=640, height=480, fx=615.2, fy=615.9, ppx=322.1, ppy=238.7)
    i = intrinsics_from_rs(intr)
    assert (i.width, i.height, i.fx, i.fy, i.cx, i.cy) == (640, 480, 615.2, 615.9, 322.1, 238.7)
