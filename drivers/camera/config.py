"""Config sections for real cameras, validated by `core.schema.load`.

The robot config holds one of these under `camera:`, chosen by its `type`
key (a tagged union in `robot/config.py`). `fake: true` asks the assembly
code to put the simulated camera in its place; the drivers here only carry
the key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from core.schema import spec
from core.types import Intrinsics


@dataclass(frozen=True)
class CalibrationConfig:
    """Pinhole intrinsics from a calibration (pixels), at the image size it was made at.

    `width`/`height` of 0 mean "the camera section's width/height". The
    camera scales these to the size it actually delivers, so a calibration
    made at 640x480 serves a 320x240 stream.
    """

    fx: float = spec(ge=1e-6, doc="focal length in x", unit="px")
    fy: float = spec(ge=1e-6, doc="focal length in y", unit="px")
    cx: float = spec(doc="principal point x", unit="px")
    cy: float = spec(doc="principal point y", unit="px")
    width: int = spec(0, ge=0, doc="image width the calibration was made at (0: the camera's width)", unit="px")
    height: int = spec(0, ge=0, doc="image height the calibration was made at (0: the camera's height)", unit="px")


@dataclass(frozen=True)
class OpenCVCameraConfig:
    """A camera read through OpenCV: a V4L2 device, a video file, a network stream or a folder of images."""

    type: Literal["opencv"] = "opencv"
    source: int | str = spec(0, doc="device index (0 = /dev/video0), /dev/videoN path, video file, "
                                    "rtsp:// or http:// stream, or a folder of numbered images")
    width: int = spec(320, ge=16, le=8192, doc="image width handed to vision", unit="px")
    height: int = spec(240, ge=16, le=8192, doc="image height handed to vision", unit="px")
    fps: float = spec(30.0, gt=0.0, le=1000.0, doc="frame rate asked of the device; playback rate of files",
                      unit="Hz")
    exposure: float | None = spec(None, doc="manual exposure in the device's own units (V4L2: 100 us steps); "
                                            "null leaves the device's automatic exposure")
    fourcc: str = spec("", doc="pixel format asked of the device, e.g. MJPG (lets USB2 webcams do 30 fps "
                               "at 640x480); empty leaves the device's default")
    hfov_deg: float = spec(60.0, gt=1.0, lt=179.0, doc="horizontal field of view, for intrinsics", unit="deg")
    calibration: CalibrationConfig | None = spec(None, doc="fx/fy/cx/cy from a calibration; overrides hfov_deg")
    loop: bool = spec(False, doc="replay a file or folder forever instead of stopping at its end")
    realtime: bool = spec(True, doc="pace file/folder playback at fps on the robot clock (false: one new "
                                    "frame each time the consumer takes one, none dropped)")
    reconnect: bool = spec(True, doc="reopen a device or stream that stops delivering (unplug, reset)")
    open_timeout: float = spec(5.0, gt=0.0, le=60.0, doc="how long open() waits for the first frame", unit="s")
    fake: bool = spec(False, doc="replace this camera with the simulated one")

    def __post_init__(self) -> None:
        if isinstance(self.source, str) and not self.source.strip():
            raise ValueError("source: empty, expected a device index, /dev/videoN, a file, a URL or a folder")
        if isinstance(self.source, int) and self.source < 0:
            raise ValueError(f"source: {self.source} is not a device index, expected 0 or more")
        if self.fourcc and len(self.fourcc) != 4:
            raise ValueError(f"fourcc: {self.fourcc!r} must be 4 characters, e.g. MJPG or YUYV")

    def intrinsics_for(self, width: int, height: int, native: tuple[int, int] | None = None) -> Intrinsics:
        """Intrinsics for the delivered `width` x `height` image.

        `native` is the size the device or file really produced before any
        resize: the field of view belongs to that image (square pixels
        there), so a stretched resize gets fx != fy rather than a wrong
        bearing.
        """
        return intrinsics_from(self.hfov_deg, self.calibration, width, height, native)


def intrinsics_from(hfov_deg: float, calibration: CalibrationConfig | None, width: int, height: int,
                    native: tuple[int, int] | None = None) -> Intrinsics:
    """Intrinsics at `width` x `height` from a calibration if given, else from the field of view (degrees)."""
    nw, nh = native if native else (width, height)
    if calibration is not None:
        cw = calibration.width or nw
        ch = calibration.height or nh
        base = Intrinsics(cw, ch, calibration.fx, calibration.fy, calibration.cx, calibration.cy)
    else:
        base = Intrinsics.from_fov(nw, nh, math.radians(hfov_deg))
    if (base.width, base.height) == (width, height):
        return base
    return base.scaled(width, height)


@dataclass(frozen=True)
class RealSenseConfig:
    """An Intel RealSense RGB-D camera through pyrealsense2 (pip install -e ".[realsense]" in the project (or pip install pyrealsense2))."""

    type: Literal["realsense"] = "realsense"
    width: int = spec(640, ge=16, le=4096, doc="colour (and aligned depth) width", unit="px")
    height: int = spec(480, ge=16, le=4096, doc="colour (and aligned depth) height", unit="px")
    fps: float = spec(30.0, gt=0.0, le=300.0, doc="stream rate; must be one the camera offers (6, 15, 30, 60)",
                      unit="Hz")
    serial: str = spec("", doc="serial number of the camera to use (empty: the first one found)")
    depth: bool = spec(True, doc="stream depth aligned to the colour image (Frame.depth, metres)")
    # 69 deg: colour sensor HFOV of the D415/D435 family (Intel RealSense D400 datasheet, "RGB FOV 69 x 42").
    hfov_deg: float = spec(69.0, gt=1.0, lt=179.0, doc="fallback field of view if the camera reports no "
                                                       "intrinsics", unit="deg")
    reconnect: bool = spec(True, doc="restart the pipeline when frames stop arriving")
    open_timeout: float = spec(5.0, gt=0.0, le=60.0, doc="how long open() waits for the first frame", unit="s")
    fake: bool = spec(False, doc="replace this camera with the simulated one")
