"""OpenCVCamera on real data made in tmp_path (an MJPG video, PNG folders) and on a scripted device.

The scripted device stands behind `capture_factory` exactly where
cv2.VideoCapture would, so open, configure, unplug and reopen run through
the driver's real code path with a real capture thread.
"""

from __future__ import annotations

import errno
import math

import cv2
import numpy as np
import pytest

from drivers.camera import (CameraBusy, CameraError, CameraNotFound, CameraPermission, OpenCVCamera,
                            OpenCVCameraConfig)
from drivers.camera.errors import device_hint
from core.clock import SimClock
from core.errors import DeviceClosed, DeviceError
from core.schema import load

WAIT = 2.0
LEVELS = [20, 60, 100, 140, 180, 220]


def _video(path, levels=LEVELS, size=(64, 48), fps=10.0):
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    assert w.isOpened()
    for v in levels:
        w.write(np.full((size[1], size[0], 3), v, np.uint8))
    w.release()
    return path


def _level(frame) -> int:
    return int(round(float(frame.image.mean())))


def _cfg(source, **kw) -> OpenCVCameraConfig:
    kw.setdefault("width", 64)
    kw.setdefault("height", 48)
    return OpenCVCameraConfig(source=str(source) if not isinstance(source, int) else source, **kw)


def test_video_file_plays_in_order_paced_by_the_clock_then_finishes_keeping_the_last_frame(tmp_path):
    clock = SimClock(5.0)
    cam = OpenCVCamera(_cfg(_video(tmp_path / "run.avi"), fps=10.0), clock)
    with cam:
        got = []
        f = cam.wait_for_frame(-1, WAIT)
        while f is not None:
            got.append((f.seq, f.timestamp, _level(f)))
            clock.advance(0.1)
            f = cam.wait_for_frame(f.seq, WAIT)
        assert [s for s, _, _ in got] == list(range(len(LEVELS)))
        assert [t for _, t, _ in got] == pytest.approx([5.0 + 0.1 * i for i in range(len(LEVELS))])
        assert all(abs(lv - want) <= 3 for (_, _, lv), want in zip(got, LEVELS))  # MJPG is lossy
        assert cam.finished and cam.frames_dropped == 0
        last = cam.latest()
        assert last.seq == len(LEVELS) - 1 and last.image.shape == (48, 64, 3) and last.image.dtype == np.uint8
        assert cam.reconnects == 0
    assert cam.closed


def test_loop_replays_a_file_forever(tmp_path):
    cam = OpenCVCamera(_cfg(_video(tmp_path / "run.avi", levels=[30, 200]), loop=True, realtime=False), SimClock())
    with cam:
        seq = -1
        while seq < 7:
            f = cam.wait_for_frame(seq, WAIT)
            assert f is not None
            seq = f.seq
        assert not cam.finished and cam.frames_captured >= 8


def test_frames_are_resized_to_the_config_and_intrinsics_follow_the_native_aspect(tmp_path):
    for n in (1, 2):
        cv2.imwrite(str(tmp_path / f"{n}.png"), np.full((40, 80, 3), 50 * n, np.uint8))  # 80x40 native, 2:1
    cam = OpenCVCamera(_cfg(tmp_path, width=40, height=40, hfov_deg=60.0), SimClock())
    with cam:
        f = cam.wait_for_frame(-1, WAIT)
        assert f.image.shape == (40, 40, 3)
        fx_native = 40.0 / math.tan(math.radians(30.0))  # half-width 40 px of the 80 px native image
        assert f.intrinsics.fx == pytest.approx(fx_native / 2.0)  # squeezed 80 -> 40 in x
        assert f.intrinsics.fy == pytest.approx(fx_native)  # height unchanged: square native pixels
        assert (f.intrinsics.width, f.intrinsics.height) == (40, 40)
        assert cam.info.details["native_size"] == (80, 40)


def test_calibration_overrides_fov_and_scales_to_the_delivered_size(tmp_path):
    _video(tmp_path / "v.avi", levels=[90], size=(64, 48))
    cfg = load(OpenCVCameraConfig, {"type": "opencv", "source": str(tmp_path / "v.avi"), "width": 32, "height": 24,
                                    "calibration": {"fx": 100, "fy": 110, "cx": 31.5, "cy": 23.5,
                                                    "width": 64, "height": 48}})
    with OpenCVCamera(cfg, SimClock()) as cam:
        f = cam.wait_for_frame(-1, WAIT)
        assert f.image.shape == (24, 32, 3)
        i = f.intrinsics
        assert (i.fx, i.fy, i.cx, i.cy) == pytest.approx((50.0, 55.0, 15.5, 11.5))


def test_image_folder_in_numeric_order_with_garbage_skipped(tmp_path):
    for n in (10, 1, 2):
        cv2.imwrite(str(tmp_path / f"{n}.png"), np.full((48, 64, 3), n * 10, np.uint8))
    (tmp_path / "5.png").write_bytes(b"garbage")
    clock = SimClock()
    with OpenCVCamera(_cfg(tmp_path, fps=20.0), clock) as cam:
        levels, f = [], cam.wait_for_frame(-1, WAIT)
        while f is not None:
            levels.append(_level(f))
            clock.advance(0.05)
            f = cam.wait_for_frame(f.seq, WAIT)
        assert levels == [10, 20, 100]
        assert cam.finished


def test_a_consumer_slower_than_the_file_gets_the_newest_frame_and_drops_are_counted(tmp_path):
    clock = SimClock()
    with OpenCVCamera(_cfg(_video(tmp_path / "v.avi"), fps=10.0), clock) as cam:
        assert cam.wait_for_frame(-1, WAIT).seq == 0
        clock.advance(0.3)  # the consumer looks again only three frame periods later
        assert cam.capture.wait_captured(4, WAIT)
        f = cam.latest()
        assert f.seq == 3 and abs(_level(f) - LEVELS[3]) <= 3
        assert cam.frames_dropped == 2  # frames 1 and 2 were never handed over, and never queued
        assert cam.latest() is f


def test_missing_device_index_and_path_name_the_device_and_the_fix():
    with pytest.raises(CameraNotFound) as e:
        OpenCVCamera(OpenCVCameraConfig(source=7), SimClock()).open()
    assert "/dev/video7" in str(e.value) and "ls /dev/video*" in str(e.value) and "cable" in str(e.value)
    with pytest.raises(CameraNotFound, match=r"/dev/video9.*no such camera"):
        OpenCVCamera(OpenCVCameraConfig(source="/dev/video9"), SimClock()).open()
    assert isinstance(e.value, DeviceError) and isinstance(e.value, FileNotFoundError)


def test_missing_unreadable_and_empty_sources_are_clear(tmp_path):
    with pytest.raises(CameraNotFound, match="nope.avi.*no such file"):
        OpenCVCamera(_cfg(tmp_path / "nope.avi"), SimClock()).open()
    (tmp_path / "junk.avi").write_bytes(b"definitely not a video" * 50)
    with pytest.raises(CameraError, match="junk.avi.*cannot decode"):
        OpenCVCamera(_cfg(tmp_path / "junk.avi"), SimClock()).open()
    (tmp_path / "empty").mkdir()
    with pytest.raises(CameraError, match="no images in the folder"):
        OpenCVCamera(_cfg(tmp_path / "empty"), SimClock()).open()


def test_device_hints_for_permission_busy_and_not_a_capture_node():
    assert isinstance(device_hint("camera 0 (/dev/video0)", errno.EACCES), CameraPermission)
    assert "video group" in str(device_hint("camera 0 (/dev/video0)", errno.EACCES))
    busy = device_hint("camera 0 (/dev/video0)", errno.EBUSY)
    assert isinstance(busy, CameraBusy) and "in use by another program" in str(busy) and "/dev/video0" in str(busy)
    other = device_hint("camera 1 (/dev/video1)", None)
    assert "another program" in str(other) and "next index" in str(other)


def test_config_rejects_nonsense():
    with pytest.raises(ValueError, match="fourcc"):
        OpenCVCameraConfig(fourcc="MJ")
    with pytest.raises(ValueError, match="source"):
        OpenCVCameraConfig(source=" ")
    with pytest.raises(ValueError, match="source"):
        OpenCVCameraConfig(source=-1)


def test_use_after_close_names_the_camera(tmp_path):
    cam = OpenCVCamera(_cfg(_video(tmp_path / "v.avi")), SimClock(), name="front")
    cam.open()
    cam.close()
    cam.close()
    assert not cam._capture.running
    with pytest.raises(DeviceClosed, match="front"):
        cam.latest()


def test_not_realtime_a_recording_goes_as_fast_as_the_consumer_and_drops_nothing(tmp_path):
    with OpenCVCamera(_cfg(_video(tmp_path / "v.avi"), realtime=False), SimClock()) as cam:
        levels, f = [], cam.wait_for_frame(-1, WAIT)
        while f is not None:
            levels.append(_level(f))
            f = cam.wait_for_frame(f.seq, WAIT)
        assert len(levels) == len(LEVELS) and all(abs(a - b) <= 3 for a, b in zip(levels, LEVELS))
        assert cam.frames_dropped == 0 and cam.finished
