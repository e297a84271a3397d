"""Frames stamped with the camera head's pan and tilt at their capture time.

A camera on a pan-tilt head knows nothing of the head, so vision would take
a frame grabbed mid-pan for one taken at the new angle. This wrapper asks
the head where it was when the frame was captured (`position_at(t)` where
the driver keeps a history, as the VISCA driver does; else the newest
position) and fills in `Frame.pan`, `tilt` and `camera_moving`.
"""

from __future__ import annotations

import dataclasses

from drivers.interfaces import FrameSource, PanTilt
from core.types import DeviceInfo, Frame, Intrinsics


class HeadStampedCamera(FrameSource):
    """A FrameSource that owns `camera` (opens and closes it) and reads `head` (owned elsewhere)."""

    def __init__(self, camera: FrameSource, head: PanTilt) -> None:
        super().__init__(camera.name)
        self.camera = camera
        self.head = head
        self._last_seq: int | None = None
        self._last: Frame | None = None

    def _open(self) -> None:
        self.camera.open()

    def _close(self) -> None:
        self.camera.close()

    def latest(self) -> Frame | None:
        frame = self.camera.latest()
        if frame is None:
            return None
        if frame.seq == self._last_seq and self._last is not None:
            return self._last
        at = getattr(self.head, "position_at", None)
        pos = at(frame.timestamp) if at is not None else self.head.position()
        stamped = dataclasses.replace(frame, pan=pos.pan, tilt=pos.tilt, camera_moving=pos.moving)
        self._last_seq, self._last = frame.seq, stamped
        return stamped

    @property
    def intrinsics(self) -> Intrinsics:
        return self.camera.intrinsics

    @property
    def info(self) -> DeviceInfo:
        return self.camera.info

    @property
    def has_depth(self) -> bool:
        return self.camera.has_depth
