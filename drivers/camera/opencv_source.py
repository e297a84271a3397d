"""A FrameSource read through OpenCV: V4L2 cameras, video files, network streams, image folders.

One driver for the camera on the robot and for recorded footage on the
bench: `source` picks which (see `OpenCVCameraConfig`). Capture runs in its
own thread with newest-frame semantics (`drivers.camera.capture`); every
frame is resized to the configured size, so vision's thresholds and the
intrinsics do not change when a device ignores the size request or a
recording was made at another resolution.

A live device or stream that stops delivering is reopened with back-off; a
recording that ends either restarts (`loop: true`) or sets `finished` and
keeps handing over its last frame.
"""

from __future__ import annotations

import errno
import logging
import os
import sys
from pathlib import Path
from typing import Any, Callable

import cv2
import numpy as np

from drivers.camera.capture import Captured, EndOfStream, FrameCapture
from drivers.camera.config import OpenCVCameraConfig
from drivers.camera.errors import CameraError, CameraNoFrames, CameraNotFound, CameraPermission, device_hint
from drivers.camera.image_folder import IMAGE_SUFFIXES, ImageFolderCapture
from drivers.camera.threaded_source import ThreadedFrameSource
from core.clock import Clock
from core.types import DeviceInfo, Frame, Intrinsics

log = logging.getLogger(__name__)

CaptureFactory = Callable[..., Any]

# V4L2_CID_EXPOSURE_AUTO menu (linux/v4l2-controls.h): 1 = V4L2_EXPOSURE_MANUAL. OpenCV's V4L2 backend
# passes CAP_PROP_AUTO_EXPOSURE through unchanged; its DirectShow/MSMF backends use 0.25 for manual.
_V4L2_EXPOSURE_MANUAL = 1.0
_OTHER_EXPOSURE_MANUAL = 0.25


def classify_source(source: int | str) -> tuple[str, int | str]:
    """('device', index or /dev path), ('stream', url), ('folder', path) or ('file', path)."""
    if isinstance(source, int):
        return "device", source
    s = source.strip()
    if s.isdigit():
        return "device", int(s)
    if "://" in s:
        return "stream", s
    if s.startswith("/dev/"):
        return "device", s
    if os.path.isdir(s):
        return "folder", s
    return "file", s


def _device_path(target: int | str) -> str | None:
    if isinstance(target, str):
        return target
    return f"/dev/video{target}" if sys.platform.startswith("linux") else None


class OpenCVCamera(ThreadedFrameSource):
    """A camera or recording as a `FrameSource`: `latest()` is the newest frame, stamped at capture.

    `capture_factory(source, api_preference)` builds the capture object
    (default `cv2.VideoCapture`); tests pass their own to script an unplug.
    `retry_initial`/`retry_max` are the reconnect back-off bounds in wall
    seconds.
    """

    def __init__(self, config: OpenCVCameraConfig, clock: Clock, name: str = "camera",
                 capture_factory: CaptureFactory = cv2.VideoCapture, *,
                 retry_initial: float = 0.2, retry_max: float = 3.0) -> None:
        super().__init__(name)
        self.config = config
        self._clock = clock
        self._factory = capture_factory
        self._retry = (retry_initial, retry_max)
        self._kind, self._target = classify_source(config.source)
        self._cap: Any = None
        self._capture: FrameCapture[np.ndarray] | None = None
        self._native: tuple[int, int] | None = None
        self._intrinsics = config.intrinsics_for(config.width, config.height)
        self._frame: Frame | None = None
        self._frames_this_pass = 0

    # ---- description -----------------------------------------------------
    @property
    def description(self) -> str:
        """The camera as a person would name it in a message: `camera 2 (/dev/video2)`."""
        if self._kind == "device":
            path = _device_path(self._target)
            if isinstance(self._target, int):
                return f"{self.name} {self._target}" + (f" ({path})" if path else "")
            return f"{self.name} ({self._target})"
        return f"{self.name} ({self._kind} {self._target})"

    @property
    def is_recording(self) -> bool:
        """A file or folder: ends instead of reconnecting; paced at `fps` when `realtime`, else by the consumer."""
        return self._kind in ("file", "folder")

    # ---- lifecycle -------------------------------------------------------
    def _open(self) -> None:
        self._check_source_exists()
        self._cap = self._make_capture()
        live = not self.is_recording
        period = 1.0 / self.config.fps if self.is_recording and self.config.realtime else None
        self._capture = FrameCapture(self._grab, self._clock, name=self.name,
                                     reopen=self._reopen if live and self.config.reconnect else None,
                                     period=period, consumer_paced=self.is_recording and not self.config.realtime,
                                     retry_initial=self._retry[0], retry_max=self._retry[1])
        self._capture.start()
        if not self._capture.wait_first(self.config.open_timeout):
            why = self._capture.last_error
            if self._capture.stop():
                self._release_cap()  # not under a thread still stuck in read(): that can crash OpenCV
            if self.is_recording:
                raise CameraError(f"{self.description}: contains no readable frames ({why or 'empty'}); "
                                  "is it a video OpenCV can decode (try MJPG in .avi or H.264 in .mp4)?")
            if why is None:
                raise CameraNoFrames(f"{self.description}: opened but sent no frame within "
                                     f"{self.config.open_timeout:g} s; is another program using it?")
            raise self._diagnose(why)
        log.info("%s: streaming %dx%d (native %s) at %s Hz", self.description, self.config.width,
                 self.config.height, self._native, self.config.fps)

    def _close(self) -> None:
        cap = self._capture
        if cap is not None and not cap.stop():
            return  # the thread is stuck inside read(); releasing under it could crash OpenCV
        self._release_cap()

    # ---- FrameSource -----------------------------------------------------
    def _make_frame(self, c: Captured[np.ndarray]) -> Frame:
        return Frame(image=c.payload, timestamp=c.timestamp, seq=c.seq, intrinsics=self._intrinsics)

    @property
    def intrinsics(self) -> Intrinsics:
        return self._intrinsics

    @property
    def info(self) -> DeviceInfo:
        backend = ""
        try:
            if self._cap is not None and hasattr(self._cap, "getBackendName"):
                backend = self._cap.getBackendName()
        except cv2.error:
            pass
        return DeviceInfo(kind="camera", model=f"opencv {backend}".strip(), port=str(self._target),
                          details={"source": self._kind, "native_size": self._native,
                                   "size": (self.config.width, self.config.height)})

    # ---- capture statistics ------------------------------------------------
    @property
    def capture(self) -> FrameCapture[np.ndarray] | None:
        """The capture thread's handle (counters, waits), None before open()."""
        return self._capture

    @property
    def finished(self) -> bool:
        """A recording reached its end (and does not loop); `latest()` keeps its last frame."""
        return self._capture is not None and self._capture.finished

    @property
    def connected(self) -> bool:
        return self._capture is not None and self._capture.connected





    # ---- opening -----------------------------------------------------------
    def _check_source_exists(self) -> None:
        if not self.is_recording:
            return
        p = Path(str(self._target))
        if not p.exists():
            raise CameraNotFound(f"{self.description}: no such file or folder; check the `source` path "
                                 f"(relative paths start from {os.getcwd()})")
        if not os.access(p, os.R_OK):
            raise CameraPermission(f"{self.description}: permission denied reading it")
        if self._kind == "folder" and not ImageFolderCapture(p).files:
            raise CameraError(f"{self.description}: no images in the folder (looked for "
                              + ", ".join(IMAGE_SUFFIXES) + ")")

    def _make_capture(self) -> Any:
        """A new capture object for the source; raises a `CameraError` naming the fix if it will not open."""
        if self._kind == "folder":
            return ImageFolderCapture(str(self._target))
        api = cv2.CAP_V4L2 if self._kind == "device" and sys.platform.startswith("linux") else cv2.CAP_ANY
        try:
            cap = self._factory(self._target, api)
        except cv2.error as exc:
            raise self._diagnose(str(exc)) from exc
        if not cap.isOpened():
            try:
                cap.release()
            except cv2.error:
                pass
            raise self._diagnose("OpenCV could not open it")
        if self._kind == "device":
            self._configure(cap)
        return cap

    def _configure(self, cap: Any) -> None:
        c = self.config
        v4l2 = sys.platform.startswith("linux")
        asks: list[tuple[str, int, float]] = []
        if c.fourcc:
            asks.append(("fourcc", cv2.CAP_PROP_FOURCC, float(cv2.VideoWriter_fourcc(*c.fourcc))))
        asks += [("width", cv2.CAP_PROP_FRAME_WIDTH, float(c.width)),
                 ("height", cv2.CAP_PROP_FRAME_HEIGHT, float(c.height)),
                 ("fps", cv2.CAP_PROP_FPS, float(c.fps)),
                 ("buffer size", cv2.CAP_PROP_BUFFERSIZE, 1.0)]  # the driver's own queue adds latency
        if c.exposure is not None:
            asks += [("manual exposure", cv2.CAP_PROP_AUTO_EXPOSURE,
                      _V4L2_EXPOSURE_MANUAL if v4l2 else _OTHER_EXPOSURE_MANUAL),
                     ("exposure", cv2.CAP_PROP_EXPOSURE, float(c.exposure))]
        for what, prop, value in asks:
            try:
                ok = cap.set(prop, value)
            except cv2.error:
                ok = False
            if not ok:
                lvl = logging.WARNING if what in ("exposure", "manual exposure", "fourcc") else logging.DEBUG
                log.log(lvl, "%s: the device refused %s = %s", self.description, what, value)
        try:
            got_fps = float(cap.get(cv2.CAP_PROP_FPS))
        except cv2.error:
            got_fps = 0.0
        if got_fps > 0 and abs(got_fps - c.fps) > 0.5:
            log.warning("%s: asked for %g fps, the device runs at %g fps", self.description, c.fps, got_fps)

    def _diagnose(self, why: str) -> CameraError:
        if self._kind == "device":
            path = _device_path(self._target)
            err: int | None = None
            if path is not None:
                try:
                    fd = os.open(path, os.O_RDWR | os.O_NONBLOCK)
                    os.close(fd)
                except OSError as exc:
                    err = exc.errno
            elif isinstance(self._target, int):
                err = errno.ENOENT
            return device_hint(self.description, err)
        if self._kind == "stream":
            return CameraError(f"{self.description}: cannot open the stream ({why}); check the URL, the "
                               "network and that the camera is serving")
        return CameraError(f"{self.description}: cannot decode it ({why}); is it a video OpenCV can read "
                           "(MJPG in .avi, H.264 in .mp4) or a folder of images?")

    def _reopen(self) -> None:
        """Called from the capture thread after a failure: drop the dead capture and open a fresh one."""
        self._release_cap()
        self._cap = self._make_capture()

    def _release_cap(self) -> None:
        cap, self._cap = self._cap, None
        if cap is not None:
            try:
                cap.release()
            except cv2.error:
                pass

    # ---- capture thread ------------------------------------------------------
    def _grab(self) -> np.ndarray | None:
        """One frame at the configured size, in BGR; None when a live read fails."""
        cap = self._cap
        if cap is None:
            return None
        ok, img = cap.read()
        if not ok or img is None:
            if not self.is_recording:
                return None
            if not self.config.loop or self._frames_this_pass == 0:
                raise EndOfStream()
            self._frames_this_pass = 0
            self._reopen()  # restart the recording from its first frame
            ok, img = self._cap.read()
            if not ok or img is None:
                raise EndOfStream()
        self._frames_this_pass += 1
        return self._normalise(img)

    def _normalise(self, img: np.ndarray) -> np.ndarray:
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        elif img.shape[2] == 4:
            img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
        if img.dtype != np.uint8:
            img = cv2.convertScaleAbs(img, alpha=255.0 / max(1.0, float(img.max())))
        h, w = img.shape[:2]
        if self._native != (w, h):
            if (w, h) != (self.config.width, self.config.height):
                log.warning("%s: delivers %dx%d, not the %dx%d asked for; resizing every frame",
                            self.description, w, h, self.config.width, self.config.height)
            self._native = (w, h)
            self._intrinsics = self.config.intrinsics_for(self.config.width, self.config.height, (w, h))
        if (w, h) != (self.config.width, self.config.height):
            img = cv2.resize(img, (self.config.width, self.config.height), interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(img)
