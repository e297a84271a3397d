"""`robot snapshot [CONFIG] --out frame.png`: one frame from the configured camera, real or simulated.

Why: `robot colours` learns a target colour from an image, and this is the
image: what the robot's own camera sees, at the resolution vision gets.
Only the camera is opened on a real robot (nothing that moves); a fully
simulated robot is stepped in lockstep until its camera has rendered.
"""

from __future__ import annotations

import time
from pathlib import Path

import cv2

from core.errors import ConfigError, RobotError


def snapshot(config: str | None, overrides: list[str], out: str, timeout: float = 5.0,
             world: str | None = None, seed: int | None = None, settle: float = 0.0) -> int:
    """Write one frame to `out` (any image format OpenCV writes, by extension); 0 on success."""
    from robot.assemble import build_robot
    from robot.config import load_config

    target = Path(out)
    if target.suffix.lower() not in (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".ppm"):
        raise ConfigError(f"--out {out}: expected an image file name (.png, .jpg, .bmp, .tif)")
    cfg = load_config(config, overrides)
    robot = build_robot(cfg, world, seed)
    lockstep = robot.runner is not None and not robot.runner.realtime
    camera = robot.camera
    opened = []
    try:
        if robot.runner is not None:
            robot.open()  # simulated or fake devices: nothing real moves
        else:
            camera = getattr(camera, "camera", camera)  # a head-stamped camera: the head itself is not needed
            camera.open()
            opened.append(camera)
        frame = None
        if lockstep:
            end = robot.clock.now() + max(timeout, settle)
            while robot.clock.now() < end:
                robot.runner.step()
                f = camera.latest()
                if f is not None and robot.clock.now() >= settle:
                    frame = f
                    break
        else:
            deadline = time.monotonic() + timeout
            while frame is None and time.monotonic() < deadline:
                frame = camera.latest()
                if frame is None:
                    time.sleep(0.02)  # a real camera's capture thread fills this; not a lockstep path
        if frame is None:
            raise RobotError(f"{camera.name}: no frame within {timeout:.1f} s; check the camera cable and that "
                             "nothing else uses the camera")
        target.parent.mkdir(parents=True, exist_ok=True)
        if not cv2.imwrite(str(target), frame.image):
            raise RobotError(f"--out {out}: OpenCV could not write the image")
        print(f"{target}: {frame.width}x{frame.height} frame {frame.seq} at {frame.timestamp:.3f} s from {camera.name}")
        return 0
    finally:
        for dev in opened:
            dev.close()
        robot.close()


__all__ = ["snapshot"]
