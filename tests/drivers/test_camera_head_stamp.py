"""A camera on a head: each frame carries the head's pan/tilt at its capture time."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np

from drivers.camera import OpenCVCamera, OpenCVCameraConfig
from drivers.camera.head_stamp import HeadStampedCamera
from core.clock import SimClock
from core.types import PanTiltLimits
from fakes.kinematics import EmptyWorld
from fakes.sim_devices import SimPanTilt


def test_frames_carry_the_head_pose_at_capture(tmp_path: Path) -> None:
    for i in range(3):
        cv2.imwrite(str(tmp_path / f"{i}.png"), np.full((60, 80, 3), 40 * i, np.uint8))
    clock = SimClock()
    world = EmptyWorld()
    head = SimPanTilt(world, clock, PanTiltLimits(-1.5, 1.5, -0.5, 0.5, 1.0, 1.0))
    cam = OpenCVCamera(OpenCVCameraConfig(source=str(tmp_path), width=80, height=60, realtime=False), clock)
    stamped = HeadStampedCamera(cam, head)
    with head, stamped:
        head.move_to(0.5, 0.1)
        for _ in range(200):  # 1 s at 5 ms: the head reaches its target at 1 rad/s
            clock.advance(0.005)
            head.poll(clock.now())
        f = cam.wait_for_frame(timeout=5.0)
        assert f is not None
        g = stamped.latest()
        assert math.isclose(g.pan, 0.5, abs_tol=1e-6) and math.isclose(g.tilt, 0.1, abs_tol=1e-6)
        assert g.image.shape == (60, 80, 3)
        assert stamped.latest() is g  # the same frame is stamped once
    assert cam.closed
