"""Call events seen by a camera: a person waving is motion that stays in one place (seed 004, section 4).

The frame is shrunk and differenced with the previous one; a cell whose
pixels keep changing for `wave_time` seconds (gaps up to `gap` allowed) is
someone waving. People walking through a cell leave it in a second or two;
cells where a robot was seen recently are ignored (a robot moves too), and
so are cells that change in fewer than `busy` of the frames since the motion
began (a blinking light changes only when it switches).
"""

from __future__ import annotations

import cv2
import numpy as np


class WaveDetector:
    def __init__(self, width: int, height: int, cell: int, wave_time: float = 3.0, gap: float = 0.4,
                 scale: int = 4, diff: int = 18, fraction: float = 0.01, busy: float = 0.7) -> None:
        self.scale, self.cell, self.diff, self.fraction = scale, cell, diff, fraction
        self.wave_time, self.gap, self.busy = wave_time, gap, busy
        self.cols = -(-width // cell)
        self.rows = -(-height // cell)
        self.prev: np.ndarray | None = None
        self.since = np.full((self.rows, self.cols), np.nan)
        self.last = np.full((self.rows, self.cols), -np.inf)
        self.robot_seen = np.full((self.rows, self.cols), -np.inf)
        self.frames = np.zeros((self.rows, self.cols))
        self.active = np.zeros((self.rows, self.cols))

    def robot_at(self, cell: tuple[int, int], t: float) -> None:
        c, r = cell
        self.robot_seen[max(0, r - 2):r + 3, max(0, c - 2):c + 3] = t

    def step(self, bgr: np.ndarray, t: float) -> list[tuple[int, int]]:
        """Cells (col, row) where someone has been waving for wave_time seconds, as of this frame."""
        h, w = bgr.shape[:2]
        # Every scale-th pixel: a waving arm covers many of them, and sampling costs nothing.
        small = cv2.cvtColor(np.ascontiguousarray(bgr[::self.scale, ::self.scale]), cv2.COLOR_BGR2GRAY)
        prev, self.prev = self.prev, small
        if prev is None:
            return []
        moving = (cv2.absdiff(small, prev) > self.diff).astype(np.float32)
        k = self.cell // self.scale
        ph, pw = self.rows * k, self.cols * k
        pad = np.zeros((ph, pw), np.float32)
        pad[:moving.shape[0], :moving.shape[1]] = moving
        frac = pad.reshape(self.rows, k, self.cols, k).mean(axis=(1, 3))
        active = frac > self.fraction
        broken = ~active & (t - self.last > self.gap)
        self.since[broken] = np.nan
        start = active & np.isnan(self.since)
        self.since[start] = t
        self.frames[start] = 0
        self.active[start] = 0
        running = ~np.isnan(self.since)
        self.frames[running] += 1
        self.active[running & active] += 1
        self.last[active] = t
        busy = self.active >= self.busy * np.maximum(self.frames, 1)
        waving = (active & busy & (t - self.since >= self.wave_time)
                  & (t - self.robot_seen > self.wave_time))
        rows, cols = np.nonzero(waving)
        return [(int(c), int(r)) for r, c in zip(rows, cols)]
