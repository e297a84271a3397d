"""Camera config sections through core.schema: defaults, bounds, tagged union, intrinsics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest
import yaml

from drivers.camera import CalibrationConfig, OpenCVCameraConfig, RealSenseConfig
from drivers.camera.config import intrinsics_from
from core.errors import ConfigError
from core.schema import load


@dataclass(frozen=True)
class _Robot:
    camera: OpenCVCameraConfig | RealSenseConfig


def test_yaml_section_picks_the_camera_by_type():
    r = load(_Robot, yaml.safe_load("camera: {type: opencv, source: /dev/video2, fps: 15, exposure: 80}"))
    assert r.camera == OpenCVCameraConfig(source="/dev/video2", fps=15.0, exposure=80.0)
    r = load(_Robot, yaml.safe_load("camera: {type: realsense, serial: '123456789012', depth: false}"))
    assert isinstance(r.camera, RealSenseConfig) and r.camera.serial == "123456789012" and not r.camera.depth


def test_index_stays_an_integer_and_paths_stay_strings():
    assert load(OpenCVCameraConfig, {"source": 1}).source == 1
    assert load(OpenCVCameraConfig, {"source": "footage/run3"}).source == "footage/run3"


def test_every_mistake_is_named_by_its_path():
    with pytest.raises(ConfigError) as e:
        load(_Robot, {"camera": {"type": "opencv", "widht": 640, "fps": 0, "hfov_deg": 200,
                                 "calibration": {"fx": 300}}}, source="kobuki.yaml")
    msg = str(e.value)
    assert msg.startswith("kobuki.yaml: ")
    for needle in ("camera.widht: unknown key (did you mean `width`?)", "camera.fps: 0.0 is out of range",
                   "camera.hfov_deg: 200.0 is out of range", "camera.calibration.fy: missing"):
        assert needle in msg
    with pytest.raises(ConfigError, match=r"camera.type: type 'usb'"):
        load(_Robot, {"camera": {"type": "usb"}})
    with pytest.raises(ConfigError, match="fourcc"):
        load(OpenCVCameraConfig, {"fourcc": "H264x"})


def test_fov_intrinsics_and_calibration_scaling():
    i = OpenCVCameraConfig(width=320, height=240, hfov_deg=90.0).intrinsics_for(320, 240)
    assert i.fx == pytest.approx(160.0) and i.fy == pytest.approx(160.0)  # tan(45 deg) = 1
    assert (i.cx, i.cy) == (159.5, 119.5)
    cal = CalibrationConfig(fx=600.0, fy=605.0, cx=319.5, cy=239.5, width=640, height=480)
    j = intrinsics_from(60.0, cal, 320, 240)
    assert (j.fx, j.fy, j.cx, j.cy) == pytest.approx((300.0, 302.5, 159.5, 119.5))
    same = intrinsics_from(60.0, CalibrationConfig(fx=300.0, fy=300.0, cx=160.0, cy=120.0), 320, 240)
    assert (same.fx, same.cx) == (300.0, 160.0)  # width/height 0: made at the camera's own size
    k = intrinsics_from(60.0, None, 320, 240, native=(640, 360))  # 16:9 squeezed to 4:3
    assert k.hfov == pytest.approx(math.radians(60.0))
    assert k.fy / k.fx == pytest.approx((240 / 360) / (320 / 640))
