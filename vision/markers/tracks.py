"""Stage 1b of seed 004: a Kalman filter per blob, so each blob keeps an identity over frames.

The blob groups of the later stages are sets of these identities: a group
that persists is the same blobs frame after frame. Association reuses the
project's gated optimal assignment (`vision.kalman`), one colour at a time
(a red blob never continues a blue track).
"""

from __future__ import annotations

import dataclasses

from vision.config import KalmanConfig, WindowConfig
from vision.kalman import KalmanTrack, assign, cost_matrix
from vision.markers.strips import StripBlob
from vision.types import Detection, Rect


def _detection(b: StripBlob) -> Detection:
    half = max(b.length, b.width) / 2.0
    box = Rect(int(b.cx - half), int(b.cy - half), max(1, int(2 * half)), max(1, int(2 * half)))
    return Detection(box=box, centroid=(b.cx, b.cy), area=b.area, label=b.colour,
                     aspect=b.length / max(b.width, 1e-6), orientation=b.angle)


class BlobTracker:
    """Tracks of strip blobs for one camera; `update` returns the blobs with their track ids set."""

    def __init__(self, width: int, height: int, max_misses: int = 3,
                 kalman: KalmanConfig | None = None) -> None:
        self.width, self.height = width, height
        self.max_misses = max_misses
        # Strips are small and the robot slow: a wider measurement noise than the follower's default.
        self.kalman = kalman or KalmanConfig(process_noise=300.0, measurement_noise=2.5, gate=13.8)
        self.window = WindowConfig()
        self.tracks: list[KalmanTrack] = []
        self.misses: dict[int, int] = {}
        self._next = 1

    def update(self, blobs: list[StripBlob], t: float) -> list[StripBlob]:
        """Associate this frame's blobs with the tracks; unmatched blobs start new tracks."""
        out: list[StripBlob] = []
        for colour in sorted({b.colour for b in blobs} | {tr.label for tr in self.tracks}):
            mine = [b for b in blobs if b.colour == colour]
            tracks = [tr for tr in self.tracks if tr.label == colour]
            for tr in tracks:
                tr.predict(t)
            dets = [_detection(b) for b in mine]
            pairs = assign(cost_matrix(tracks, dets)) if tracks and dets else []
            used = set()
            for ti, di in pairs:
                tracks[ti].update(dets[di], t)
                self.misses[tracks[ti].id] = 0
                out.append(dataclasses.replace(mine[di], track_id=tracks[ti].id))
                used.add(di)
            matched = {tracks[ti].id for ti, _ in pairs}
            for tr in tracks:
                if tr.id not in matched:
                    self.misses[tr.id] = self.misses.get(tr.id, 0) + 1
            for di, b in enumerate(mine):
                if di in used:
                    continue
                tr = KalmanTrack(self._next, dets[di], t, self.width, self.height, self.window, self.kalman)
                self.tracks.append(tr)
                self.misses[tr.id] = 0
                out.append(dataclasses.replace(b, track_id=self._next))
                self._next += 1
        dead = {i for i, m in self.misses.items() if m > self.max_misses}
        if dead:
            self.tracks = [tr for tr in self.tracks if tr.id not in dead]
            for i in dead:
                del self.misses[i]
        return out
