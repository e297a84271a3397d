"""Attention (seed 000): several candidate trackers may run; one criterion picks the one to follow.

Seed 004 adds a persistence interval: a candidate is trusted (reported and
eligible) only after it has been tracked for a minimum time, so reflections
and single-frame noise never steer the robot. A track the consumer declined (`declined`: the
behaviour found it is a look-alike, not the target) is never chosen. Once a target is followed it
stays followed while its tracker lives, unless a rival beats it on the
criterion by `switch_margin` (hysteresis: two near-equal blobs do not make
the camera flick between them). While the followed target is hidden inside
a bigger blob of its own colour (a twin passing in front, see
vision.pipeline) it is never swapped for a rival: the rival is most likely
the very object hiding it, nearer and so larger.
"""

from __future__ import annotations

import logging
import math
from typing import Sequence

from vision.config import AttentionConfig, TargetConfig
from vision.predictive import Track

log = logging.getLogger(__name__)


class Attention:
    """Chooses the followed track each frame; remembers where the followed target was last."""

    def __init__(self, cfg: AttentionConfig, target: TargetConfig) -> None:
        self.cfg = cfg
        self.target = target
        self.followed: int | None = None
        self.last_position: tuple[float, float] | None = None
        # tracks the consumer (the follow behaviour) has found not to be the target (a still look-alike
        # where the moving target was not): never chosen while another trusted candidate exists, and never
        # followed on alone, so the target seen beside one is followed, not the twin
        self.declined: frozenset[int] = frozenset()
        # tracks whose blob lies at a height the target cannot be at (vision.height_check): never chosen
        self.implausible: frozenset[int] = frozenset()

    def trusted(self, track: Track, t: float) -> bool:
        """Past the persistence interval, and moving (or still) as the target definition asks."""
        if track.age(t) < self.cfg.persistence - 1e-9:
            return False
        if self.target.moving != "any":
            speed = math.hypot(*track.velocity)
            moving = speed >= self.target.min_speed
            if moving != (self.target.moving == "moving"):
                return False
        return True

    def score(self, track: Track, t: float) -> float:
        """Bigger is better, for the configured criterion."""
        c = self.cfg.criterion
        if c == "largest":
            return track.area
        if c == "persistent":
            return track.hits + track.age(t)
        if c == "colour":
            return track.score * (1.0 + 0.01 * track.hits)
        # closest to the followed target's last position (or to the image centre before that)
        ref = self.last_position
        if ref is None:
            return 1.0 / (1.0 + track.area ** -1)  # nothing to be close to yet: prefer larger
        x, y = track.centroid
        return 1.0 / (1.0 + math.hypot(x - ref[0], y - ref[1]))

    def choose(self, tracks: Sequence[Track], t: float) -> int | None:
        """The id of the track to follow, or None when no trusted candidate exists."""
        eligible = [tr for tr in tracks if self.trusted(tr, t) and tr.id not in self.declined
                    and tr.id not in self.implausible]
        if not eligible:
            if self.followed is not None:
                log.debug("attention: no trusted candidate, followed %s dropped", self.followed)
            self.followed = None
            return None
        best = max(eligible, key=lambda tr: self.score(tr, t))
        current = next((tr for tr in eligible if tr.id == self.followed), None)
        if current is not None and current.search.occluded_frames > 0:
            best = current
        elif current is not None and best is not current and self.cfg.criterion != "closest":
            if self.score(best, t) < self.cfg.switch_margin * self.score(current, t):
                best = current
        elif current is not None:
            best = current  # "closest" to the followed target's own track is that track
        if best.id != self.followed:
            log.info("attention: following target %s (%s)", best.id, self.cfg.criterion)
        self.followed = best.id
        self.last_position = best.centroid
        return best.id
