"""Stages 3-4 of seed 004: which blob group is each robot (persistence, stickiness), and where it is.

A group counts as a robot only after it has been seen in `persistence`
consecutive frames (the seed's persistence time interval; 10 frames = 0.66 s
at its 15 fps), scored by its average likelihood over them. A robot keeps
the group it had while that group is still seen; when some of its blobs are
lost it takes the group sharing most blobs with it, and grows back when the
missing blobs return. Otherwise it takes the group with most blobs, ties to
the higher average likelihood (section 5.4.3). Robots are told apart by
their colour patterns: a group matching two robots' models says nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vision.markers.geometry import group_axis
from vision.markers.model import MarkerModel
from vision.markers.patterns import Pattern, PatternMatcher
from vision.markers.strips import find_strips
from vision.markers.tracks import BlobTracker


TAKEOVER = 5.0  # average-likelihood ratio at which a rival group takes a robot from the group it holds


@dataclass(frozen=True)
class RobotSighting:
    """One robot seen in one frame: marker centre (px), heading in the image (rad, x right, y down), quality."""

    robot: str
    u: float
    v: float
    heading: float
    front_known: bool
    blobs: int
    likelihood: float
    avg_likelihood: float
    blob_ids: frozenset[int]


class MarkerDetector:
    """Frames in, robot sightings out, for one camera. Not thread-safe; one per camera."""

    def __init__(self, markers: list[MarkerModel], width: int, height: int, persistence: int = 10,
                 colours=None) -> None:
        if not markers:
            raise ValueError("at least one marker model is needed")
        self.markers = {m.name: m for m in markers}
        self.aspect = markers[0].aspect
        self.matcher = PatternMatcher(markers)
        self.tracker = BlobTracker(width, height)
        self.persistence = persistence
        self.colours = colours
        self.frame = 0
        self.history: dict[frozenset[int], list[float]] = {}  # key -> likelihoods of consecutive frames to now
        self.selected: dict[str, frozenset[int]] = {}
        self.last_heading: dict[str, float] = {}
        self.stage_times: dict[str, float] = {}

    def process(self, bgr: np.ndarray, t: float) -> list[RobotSighting]:
        blobs = self.tracker.update(find_strips(bgr, self.aspect, colours=self.colours), t)
        patterns = self.matcher.match(blobs)
        return self._decide(patterns)

    def _decide(self, patterns: list[Pattern]) -> list[RobotSighting]:
        self.frame += 1
        hist: dict[frozenset[int], list[float]] = {}
        for p in patterns:
            past = self.history.get(p.key, [])
            hist[p.key] = (past + [p.likelihood])[-max(self.persistence, 1):]
        old, self.history = self.history, hist
        out: list[RobotSighting] = []
        used: set[int] = set()
        for robot in sorted(self.markers):
            mine = [p for p in patterns if p.robots == {robot} and not (p.key & used)]
            prev = self.selected.get(robot)
            # A robot already found keeps its lineage: groups sharing blobs with its last one need no
            # new persistence (a blob re-identified, a strip entering or leaving the view).
            persistent = [p for p in mine if len(hist[p.key]) >= self.persistence
                          or (prev is not None and p.key & prev)]
            choice = self._choose(persistent, prev)
            if choice is None:
                self.selected.pop(robot, None)
                continue
            if prev is not None and choice.key != prev and prev in old and len(hist[choice.key]) < len(old[prev]):
                hist[choice.key] = (old[prev] + hist[choice.key])[-max(self.persistence, 1):]
            self.selected[robot] = choice.key
            used |= choice.key
            out.append(self._sighting(robot, choice))
        return out

    def _avg(self, p: Pattern) -> float:
        h = self.history[p.key]
        return sum(h) / len(h)

    def _choose(self, cands: list[Pattern], prev: frozenset[int] | None) -> Pattern | None:
        if not cands:
            return None
        best = max(cands, key=lambda p: (len(p.key), self._avg(p)))
        if prev is None:
            return best
        held = None
        grown = [p for p in cands if p.key >= prev]
        if grown:
            held = max(grown, key=lambda p: (len(p.key), self._avg(p)))
        else:
            shared = [p for p in cands if p.key & prev]
            if shared:
                held = max(shared, key=lambda p: (len(p.key & prev), len(p.key), self._avg(p)))
        if held is None:
            return best
        # Beyond the seed: a group met first (a reflection entering the view before the robot) would hold
        # the robot for as long as it lasts; a persistent group at least as large and far likelier wins.
        rival = [p for p in cands if len(self.history[p.key]) >= self.persistence and not (p.key & held.key)]
        if rival:
            r = max(rival, key=lambda p: (len(p.key), self._avg(p)))
            if len(r.key) >= len(held.key) and self._avg(r) > TAKEOVER * self._avg(held):
                return r
        return held

    def _sighting(self, robot: str, p: Pattern) -> RobotSighting:
        m = self.markers[robot]
        ax, ay = group_axis(list(p.blobs))
        senses = {s for s, _, _ in p.matches[robot]}
        front_known = len(senses) == 1
        if front_known:
            sense = senses.pop()
        else:
            # Both senses fit: keep the one nearest the heading this robot had last.
            last = self.last_heading.get(robot)
            sense = 1
            if last is not None and math.cos(math.atan2(ay, ax) - last) < 0:
                sense = -1
        ux, uy = sense * ax, sense * ay
        rx, ry = -uy, ux
        # Centre of the whole marker from each blob and the model strip it matched.
        s, mp, seq = next((s_, mp_, seq_) for s_, mp_, seq_ in p.matches[robot] if s_ == sense)
        cu = cv = 0.0
        for b, k in zip(seq, mp.strips):
            pu, pv = m.points[k]
            h = b.length
            cu += b.cx - (pu * rx + pv * ux) * h
            cv += b.cy - (pu * ry + pv * uy) * h
        cu /= len(seq)
        cv /= len(seq)
        heading = math.atan2(uy, ux)
        self.last_heading[robot] = heading
        return RobotSighting(robot, cu, cv, heading, front_known, len(p.key), p.likelihood, self._avg(p), p.key)
