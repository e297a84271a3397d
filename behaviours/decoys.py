"""Things that look like the target but are not: remembered where they stand, in the odometry frame.

Why: a same-coloured twin (or a box of the target's hue) matches the
target's model as well as the target does, so confidence cannot tell them
apart, and after a loss the re-acquisition gate (the target's speed times
the time lost) grows wide enough to take a twin across the room. But while
the robot follows a target that moves, another candidate that stands still
somewhere else in the same frames is, by that alone, not the target. Its
place is kept, and a candidate found there later while searching or
re-acquiring is turned down. Only while the followed target moves: a robot
that took the twin at the start (both standing still) must not learn the
real target as a decoy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class _Sightings:
    """One candidate track's first world position and when, and how often it was seen since."""

    x: float
    y: float
    since: float
    tolerance: float  # m: how far its sightings may stray from the first and it still stands still
    n: int = 1


class DecoyMemory:
    """Where still look-alikes were seen while the followed target moved."""

    def __init__(self, min_time: float = 1.0, min_sightings: int = 10, still_within: float = 0.15,
                 range_share: float = 0.05, apart: float = 0.6, radius: float = 0.5, limit: int = 16) -> None:
        self.min_time = min_time  # s: a candidate must be seen standing still this long to count...
        self.min_sightings = min_sightings  # ...in at least this many frames
        # m, plus this share of its range (a camera's range reads less exactly far away): "standing still"
        self.still_within = still_within
        self.range_share = range_share
        self.apart = apart  # m: and it stands at least this far from the followed target
        self.radius = radius  # m: a candidate this near a decoy (plus the range share) is the decoy
        self.limit = limit
        self._seen: dict[int, _Sightings] = {}
        self.decoys: list[tuple[float, float]] = []

    def observe(self, track_id: int, x: float, y: float, range_m: float, target_x: float, target_y: float,
                stamp: float) -> None:
        """A candidate other than the followed target at (x, y), `range_m` from the camera, in the frame of
        `stamp` where the moving target is at (target_x, target_y)."""
        if math.hypot(x - target_x, y - target_y) < self.apart:
            self._seen.pop(track_id, None)  # beside the target: perhaps the target itself, split in two
            return
        s = self._seen.get(track_id)
        if s is None:
            self._seen[track_id] = _Sightings(x, y, stamp, self.still_within + self.range_share * range_m)
            return
        if math.hypot(x - s.x, y - s.y) > s.tolerance:
            self._seen.pop(track_id)  # it moves: perhaps a second walker, not a fixed look-alike
            return
        s.n += 1
        if s.n >= self.min_sightings and stamp - s.since >= self.min_time:
            del self._seen[track_id]
            if not self.near(s.x, s.y, 0.0):
                self.decoys.append((s.x, s.y))
                del self.decoys[:-self.limit]

    def near(self, x: float, y: float, range_m: float) -> bool:
        """Whether (x, y), seen from `range_m` away, is where a decoy stands."""
        gate = self.radius + self.range_share * range_m
        return any(math.hypot(x - dx, y - dy) <= gate for dx, dy in self.decoys)
