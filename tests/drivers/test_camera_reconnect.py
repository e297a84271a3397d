"""A scripted V4L2-like device behind `capture_factory`: configuration, unplug, reconnect.

`BenchDevice` behaves as a USB camera does through cv2.VideoCapture: while
unplugged it cannot be opened (isOpened() is False) and reads fail; each
read blocks until the test "exposes" a frame, so the test decides exactly
how many frames exist.
"""

from __future__ import annotations

import logging
import threading

import cv2
import numpy as np
import pytest

from drivers.camera import CameraBusy, OpenCVCamera, OpenCVCameraConfig
from core.clock import SimClock

WAIT = 2.0


class BenchDevice:
    def __init__(self, size=(64, 48), read_timeout: float = WAIT) -> None:
        self.size = size
        self.read_timeout = read_timeout
        self.free = False
        self.plugged = True
        self.exposures = threading.Semaphore(0)
        self.opens = 0
        self.failed_opens = 0
        self.failed_open_event = threading.Event()
        self.props: list[dict[int, float]] = []
        self.counter = 0

    def factory(self, source, api):
        self.opens += 1
        if not self.plugged:
            self.failed_opens += 1
            if self.failed_opens >= 2:
                self.failed_open_event.set()
        self.last = BenchCapture(self, source, api)
        return self.last

    def expose(self, n: int = 1) -> None:
        for _ in range(n):
            self.exposures.release()

    def free_run(self) -> None:
        """Stop gating reads, so the capture thread is never left blocked when the camera closes."""
        self.free = True
        self.exposures.release()


class BenchCapture:
    def __init__(self, dev: BenchDevice, source, api) -> None:
        self.dev = dev
        self.source, self.api = source, api
        self.opened = dev.plugged
        self.props: dict[int, float] = {}
        dev.props.append(self.props)

    def isOpened(self):  # noqa: N802
        return self.opened

    def set(self, prop, value):
        if prop in (cv2.CAP_PROP_FRAME_WIDTH, cv2.CAP_PROP_FRAME_HEIGHT):  # this camera ignores size requests
            return False
        self.props[prop] = value
        return True

    def get(self, prop):
        return self.props.get(prop, 0.0)

    def read(self):
        if not self.opened or not self.dev.plugged:
            return False, None
        if not self.dev.free and not self.dev.exposures.acquire(timeout=self.dev.read_timeout):
            return False, None
        if not self.dev.plugged:
            return False, None  # the cable was pulled mid-read
        self.dev.counter += 1
        w, h = self.dev.size
        return True, np.full((h, w, 3), self.dev.counter % 256, np.uint8)

    def release(self):
        self.opened = False


def _camera(dev: BenchDevice, source: int | str = 0, **kw) -> OpenCVCamera:
    cfg = OpenCVCameraConfig(source=source, width=32, height=24, **kw)
    return OpenCVCamera(cfg, SimClock(), name="camera", capture_factory=dev.factory,
                        retry_initial=0.005, retry_max=0.02)


def test_open_asks_v4l2_for_size_rate_exposure_and_resizes_what_the_device_ignored(caplog):
    dev = BenchDevice(size=(64, 48))
    caplog.set_level(logging.WARNING, logger="drivers.camera.opencv_source")
    cam = _camera(dev, fps=15.0, exposure=120.0, fourcc="MJPG")
    dev.expose(1)
    with cam:
        props = dev.props[0]
        assert props[cv2.CAP_PROP_FPS] == 15.0
        assert props[cv2.CAP_PROP_AUTO_EXPOSURE] == 1.0  # V4L2_EXPOSURE_MANUAL
        assert props[cv2.CAP_PROP_EXPOSURE] == 120.0
        assert props[cv2.CAP_PROP_FOURCC] == float(cv2.VideoWriter_fourcc(*"MJPG"))
        assert props[cv2.CAP_PROP_BUFFERSIZE] == 1.0
        f = cam.wait_for_frame(-1, WAIT)
        assert f.image.shape == (24, 32, 3) and int(f.image[0, 0, 0]) == 1
        assert any("delivers 64x48, not the 32x24" in r.getMessage() for r in caplog.records)
        assert any("refused width" in r.getMessage() for r in caplog.records) is False  # size refusals: debug only
        assert cam.connected
        dev.free_run()


def test_without_exposure_the_automatic_exposure_is_left_alone():
    dev = BenchDevice(size=(32, 24))
    dev.expose(1)
    with _camera(dev) as cam:
        assert cam.wait_for_frame(-1, WAIT) is not None
        assert cv2.CAP_PROP_AUTO_EXPOSURE not in dev.props[0] and cv2.CAP_PROP_EXPOSURE not in dev.props[0]
        dev.free_run()


def test_reconnects_after_an_unplug_and_frames_resume(caplog):
    dev = BenchDevice(size=(32, 24))
    caplog.set_level(logging.INFO, logger="drivers.camera.capture")
    cam = _camera(dev)
    dev.expose(2)
    with cam:
        assert cam.capture.wait_captured(2, WAIT)
        before = cam.latest()
        dev.plugged = False
        dev.expose(1)  # wakes the blocked read, which now sees the cable gone
        assert dev.failed_open_event.wait(WAIT), "the driver never tried to reopen"
        assert not cam.connected
        assert cam.latest() is before  # the last good frame stays; the loop judges it stale by its timestamp
        assert "no such camera" in (cam.last_error or "")  # the reopen failure names the fix
        dev.plugged = True
        dev.expose(1)
        f = cam.wait_for_frame(before.seq, WAIT)
        assert f is not None and f.seq == before.seq + 1
        assert cam.reconnects == 1 and cam.connected
        assert dev.opens == 2 + dev.failed_opens
        messages = [r.getMessage() for r in caplog.records]
        assert any("lost the camera" in m for m in messages) and any("reconnected" in m for m in messages)
        dev.free_run()


def test_reconnect_off_stops_capture_after_an_unplug():
    dev = BenchDevice(size=(32, 24))
    cam = _camera(dev, reconnect=False)
    dev.expose(1)
    with cam:
        first = cam.wait_for_frame(-1, WAIT)
        dev.plugged = False
        dev.expose(1)
        assert cam.wait_for_frame(first.seq, WAIT) is None  # the thread ended; no hang
        assert dev.opens == 1 and not cam.connected and cam.latest() is first


def test_a_device_that_opens_but_never_sends_a_frame_is_reported_with_the_likely_cause():
    dev = BenchDevice(read_timeout=0.05)
    # /dev/null opens like a device node but, like a busy camera or a metadata node, never streams.
    cam = _camera(dev, source="/dev/null")
    with pytest.raises(CameraBusy) as e:
        cam.open()
    msg = str(e.value)
    assert msg.startswith("camera (/dev/null): ") and "in use by another program" in msg and "next index" in msg
    assert not cam.capture.running


def test_the_device_is_opened_through_v4l2_by_index():
    dev = BenchDevice(size=(32, 24))
    dev.expose(1)
    with _camera(dev, source=3) as cam:
        assert cam.wait_for_frame(-1, WAIT) is not None
        assert cam.description == "camera 3 (/dev/video3)"
        dev.free_run()
    assert dev.opens == 1 and (dev.last.source, dev.last.api) == (3, cv2.CAP_V4L2)
    assert not dev.last.opened  # released on close
    assert cam.capture is not None and not cam.capture.running
