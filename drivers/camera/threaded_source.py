"""What every camera with a capture thread shares: newest-frame hand-off, waiting, and the thread's counters.

A subclass sets `self._capture` (a `FrameCapture`) when it opens and turns
one captured payload into a `Frame` in `_make_frame`.
"""

from __future__ import annotations

from typing import Any

from drivers.camera.capture import Captured, FrameCapture
from drivers.interfaces import FrameSource
from core.types import Frame


class ThreadedFrameSource(FrameSource):
    """A FrameSource fed by a `FrameCapture` thread; one Frame object per captured frame."""

    _capture: FrameCapture | None = None
    _frame: Frame | None = None

    def _make_frame(self, c: Captured[Any]) -> Frame:
        raise NotImplementedError

    def _to_frame(self, c: Captured[Any] | None) -> Frame | None:
        if c is None:
            return None
        f = self._frame
        if f is None or f.seq != c.seq:
            f = self._make_frame(c)
            self._frame = f
        return f

    def latest(self) -> Frame | None:
        self._check_not_closed()
        cap = self._capture
        return self._to_frame(cap.latest() if cap is not None else None)

    def wait_for_frame(self, after_seq: int = -1, timeout: float = 1.0) -> Frame | None:
        """Block up to `timeout` wall seconds for a frame newer than `after_seq` (tools and tests)."""
        self._check_not_closed()
        cap = self._capture
        return self._to_frame(cap.wait_newer(after_seq, timeout) if cap is not None else None)

    @property
    def frames_captured(self) -> int:
        return self._capture.frames_captured if self._capture else 0

    @property
    def frames_dropped(self) -> int:
        return self._capture.frames_dropped if self._capture else 0

    @property
    def reconnects(self) -> int:
        return self._capture.reconnects if self._capture else 0

    @property
    def last_error(self) -> str | None:
        return self._capture.last_error if self._capture else None
