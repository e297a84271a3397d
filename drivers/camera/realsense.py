"""An Intel RealSense RGB-D camera as a FrameSource: colour plus depth aligned to it, in metres.

pyrealsense2 is an optional extra (`pip install -e ".[realsense]" in the project (or pip install pyrealsense2)`) and
is imported only inside `open()`, so a robot without one never needs it.
Depth is aligned to the colour image with `rs.align(rs.stream.color)`, so
pixel (u, v) of `Frame.depth` is the range of pixel (u, v) of `Frame.image`;
the camera's z16 units become metres with the device's own depth scale
(librealsense docs, "Depth scale": metres per z16 unit, 0.001 on the D400
family). Intrinsics come from the camera's factory calibration.

The pure conversion helpers at the top are what can be tested without the
hardware.
"""

from __future__ import annotations

import logging
from typing import Any

import cv2
import numpy as np

from drivers.camera.capture import Captured, FrameCapture
from drivers.camera.config import RealSenseConfig, intrinsics_from
from drivers.camera.errors import CameraBusy, CameraError, CameraNoFrames, CameraNotFound, CameraUnavailable
from core.clock import Clock
from drivers.camera.threaded_source import ThreadedFrameSource
from core.types import DeviceInfo, Frame, Intrinsics

log = logging.getLogger(__name__)

INSTALL_HINT = "pip install -e '.[realsense]' in the project checkout (or pip install pyrealsense2)"
_FRAME_WAIT_MS = 1000  # wait_for_frames deadline: a live camera at >= 6 fps always answers by then


# ---- pure helpers -----------------------------------------------------------
def depth_to_metres(raw: np.ndarray, scale: float) -> np.ndarray:
    """z16 depth units to float32 metres; 0 (no return) stays 0, which Frame documents as unknown."""
    if raw.ndim != 2:
        raise ValueError(f"depth image must be H x W, got shape {raw.shape}")
    if not scale > 0:
        raise ValueError(f"depth scale must be > 0 metres per unit, got {scale}")
    return raw.astype(np.float32) * np.float32(scale)


def colour_to_bgr(raw: np.ndarray, fmt: str) -> np.ndarray:
    """A RealSense colour buffer in format `fmt` (bgr8, rgb8, bgra8, rgba8, yuyv, y8) as a new BGR uint8 image."""
    fmt = fmt.lower()
    if fmt == "bgr8":
        return np.array(raw, dtype=np.uint8, copy=True)
    if fmt == "rgb8":
        return cv2.cvtColor(raw, cv2.COLOR_RGB2BGR)
    if fmt == "bgra8":
        return cv2.cvtColor(raw, cv2.COLOR_BGRA2BGR)
    if fmt == "rgba8":
        return cv2.cvtColor(raw, cv2.COLOR_RGBA2BGR)
    if fmt == "yuyv":
        return cv2.cvtColor(raw.reshape(raw.shape[0], -1, 2), cv2.COLOR_YUV2BGR_YUYV)
    if fmt == "y8":
        return cv2.cvtColor(raw, cv2.COLOR_GRAY2BGR)
    raise ValueError(f"unsupported RealSense colour format {fmt!r}, expected bgr8, rgb8, bgra8, rgba8, yuyv or y8")


def intrinsics_from_rs(intr: Any) -> Intrinsics:
    """Our Intrinsics from an `rs.intrinsics` (width, height, fx, fy, ppx, ppy; distortion ignored)."""
    return Intrinsics(int(intr.width), int(intr.height), float(intr.fx), float(intr.fy),
                      float(intr.ppx), float(intr.ppy))


def import_realsense() -> Any:
    """pyrealsense2, or a `CameraUnavailable` saying how to install it."""
    try:
        import pyrealsense2 as rs  # type: ignore[import-not-found]
    except ImportError as exc:
        raise CameraUnavailable(f"realsense: pyrealsense2 is not installed; `{INSTALL_HINT}` (Intel ships "
                                "wheels for x86-64; on ARM boards build librealsense with its Python "
                                "bindings)") from exc
    if not hasattr(rs, "pipeline"):  # some builds nest the extension module one level down
        from pyrealsense2 import pyrealsense2 as rs  # type: ignore[import-not-found,no-redef]
    return rs


# ---- the driver ---------------------------------------------------------------
class RealSenseCamera(ThreadedFrameSource):
    """Colour frames with aligned depth (`Frame.depth`, float32 metres, 0 where unknown)."""

    def __init__(self, config: RealSenseConfig, clock: Clock, name: str = "camera", *,
                 retry_initial: float = 0.5, retry_max: float = 5.0) -> None:
        super().__init__(name)
        self.config = config
        self._clock = clock
        self._retry = (retry_initial, retry_max)
        self._rs: Any = None
        self._pipe: Any = None
        self._align: Any = None
        self._depth_scale = 0.001
        self._device: dict[str, str] = {}
        self._capture: FrameCapture[tuple[np.ndarray, np.ndarray | None]] | None = None
        self._intrinsics = intrinsics_from(config.hfov_deg, None, config.width, config.height)
        self._frame: Frame | None = None

    @property
    def description(self) -> str:
        return f"{self.name} (realsense{' ' + self.config.serial if self.config.serial else ''})"

    def _open(self) -> None:
        self._rs = import_realsense()
        self._start_pipeline()
        self._capture = FrameCapture(self._grab, self._clock, name=self.name,
                                     reopen=self._restart if self.config.reconnect else None,
                                     retry_initial=self._retry[0], retry_max=self._retry[1])
        self._capture.start()
        if not self._capture.wait_first(self.config.open_timeout):
            why = self._capture.last_error or "nothing arrived"
            self._capture.stop()
            self._stop_pipeline()
            raise CameraNoFrames(f"{self.description}: started but sent no frame within "
                                 f"{self.config.open_timeout:g} s ({why}); check the USB 3 cable")

    def _close(self) -> None:
        if self._capture is not None and not self._capture.stop():
            return
        self._stop_pipeline()

    def _start_pipeline(self) -> None:
        rs, c = self._rs, self.config
        pipe, cfg = rs.pipeline(), rs.config()
        if c.serial:
            cfg.enable_device(c.serial)
        cfg.enable_stream(rs.stream.color, c.width, c.height, rs.format.bgr8, int(round(c.fps)))
        if c.depth:
            cfg.enable_stream(rs.stream.depth, c.width, c.height, rs.format.z16, int(round(c.fps)))
        try:
            profile = pipe.start(cfg)
        except RuntimeError as exc:
            raise self._diagnose(str(exc)) from exc
        dev = profile.get_device()
        try:
            self._device = {"model": dev.get_info(rs.camera_info.name),
                            "serial": dev.get_info(rs.camera_info.serial_number),
                            "firmware": dev.get_info(rs.camera_info.firmware_version)}
        except RuntimeError:
            self._device = {}
        if c.depth:
            self._depth_scale = float(dev.first_depth_sensor().get_depth_scale())
            self._align = rs.align(rs.stream.color)
        try:
            self._intrinsics = intrinsics_from_rs(
                profile.get_stream(rs.stream.color).as_video_stream_profile().get_intrinsics())
        except RuntimeError:
            log.warning("%s: camera reports no intrinsics; using hfov_deg=%g", self.description, c.hfov_deg)
        self._pipe = pipe
        log.info("%s: %s streaming %dx%d at %g Hz, depth %s", self.description, self._device.get("model", "?"),
                 c.width, c.height, c.fps, "on" if c.depth else "off")

    def _diagnose(self, text: str) -> CameraError:
        low = text.lower()
        if "no device connected" in low or "couldn't find" in low or "no device" in low:
            which = f"with serial {self.config.serial} " if self.config.serial else ""
            return CameraNotFound(f"{self.description}: no RealSense camera {which}found ({text}); check the "
                                  "USB 3 cable and `rs-enumerate-devices`")
        if "resolve" in low:
            return CameraError(f"{self.description}: the camera does not offer {self.config.width}x"
                               f"{self.config.height} at {self.config.fps:g} fps ({text}); "
                               "`rs-enumerate-devices` lists its modes")
        if "busy" in low:
            return CameraBusy(f"{self.description}: is in use by another program ({text}); close it and retry")
        return CameraError(f"{self.description}: cannot start ({text})")

    def _stop_pipeline(self) -> None:
        pipe, self._pipe = self._pipe, None
        if pipe is not None:
            try:
                pipe.stop()
            except RuntimeError:
                pass

    def _restart(self) -> None:
        self._stop_pipeline()
        self._start_pipeline()

    def _grab(self) -> tuple[np.ndarray, np.ndarray | None] | None:
        pipe = self._pipe
        if pipe is None:
            return None
        frames = pipe.wait_for_frames(_FRAME_WAIT_MS)  # raises RuntimeError on timeout: a failed grab
        if self._align is not None:
            frames = self._align.process(frames)
        colour = frames.get_color_frame()
        if not colour:
            return None
        # Copies: librealsense recycles a frame's buffer once the frame object is released.
        image = colour_to_bgr(np.asanyarray(colour.get_data()), "bgr8")
        depth = None
        if self.config.depth:
            d = frames.get_depth_frame()
            if d:
                depth = depth_to_metres(np.asanyarray(d.get_data()), self._depth_scale)
        return image, depth

    # ---- FrameSource -----------------------------------------------------
    def _make_frame(self, c: Captured[tuple[np.ndarray, np.ndarray | None]]) -> Frame:
        image, depth = c.payload
        return Frame(image=image, timestamp=c.timestamp, seq=c.seq, intrinsics=self._intrinsics, depth=depth)

    @property
    def intrinsics(self) -> Intrinsics:
        return self._intrinsics

    @property
    def has_depth(self) -> bool:
        return self.config.depth

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(kind="camera", model=self._device.get("model", "RealSense"),
                          firmware=self._device.get("firmware", ""),
                          serial=self._device.get("serial", self.config.serial),
                          details={"depth_scale_m": self._depth_scale, "depth": self.config.depth})



