"""Whether a camera's own view changed for good (it was turned, moved or knocked): its cells now see other floor.

The neighbourhood map is per image cell. After a camera is moved, a cell
that used to overlap a neighbour may now look at floor no robot crosses;
the Bayes filter then never gets the misses that would unlearn it, and the
stale cell keeps pulling the guidance target (the region's centre) toward
where the overlap used to be. So the agent watches its own background: a
small grey thumbnail of the frame, followed slowly (lighting drifts), and
compared with each new frame. Robots, people and blinking lamps change a
few thumbnail pixels; a moved camera changes most of them, frame after
frame. When `share` of the thumbnail has differed by more than `level`
grey levels for `frames` frames in a row, the view has changed: the new
picture becomes the reference and the caller forgets what its cells knew.
"""

from __future__ import annotations

import cv2
import numpy as np


class ViewChange:
    def __init__(self, size: tuple[int, int] = (40, 30), level: float = 8.0, share: float = 0.3,
                 frames: int = 5, follow: float = 0.02) -> None:
        self.size, self.level, self.share, self.frames, self.follow = size, level, share, frames, follow
        self.reference: np.ndarray | None = None
        self.changed_for = 0
        self.changes = 0
        self.last_share = 0.0

    def step(self, bgr: np.ndarray) -> bool:
        """One frame; True on the frame where the view is found to have changed (once per change)."""
        grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY) if bgr.ndim == 3 else bgr
        thumb = cv2.resize(grey, self.size, interpolation=cv2.INTER_AREA).astype(np.float32)
        if self.reference is None:
            self.reference = thumb
            return False
        self.last_share = float(np.mean(np.abs(thumb - self.reference) > self.level))
        if self.last_share > self.share:
            self.changed_for += 1
            if self.changed_for >= self.frames:
                self.reference, self.changed_for = thumb, 0
                self.changes += 1
                return True
            return False
        self.changed_for = 0
        self.reference += self.follow * (thumb - self.reference)
        return False
