"""Seed 004's dynamic neighbourhood detection (section 5.1): per other camera, a binary Bayes filter per cell.

Each camera divides its view into square cells. When it sees a robot in a
cell, it asks whether any other camera saw the same robot at the same time:
yes raises that cell's log-odds of overlapping the other camera's view, no
lowers it. Log-odds are clamped, so a cell never becomes so certain that it
cannot be unlearnt: when a camera dies or is turned, the detections it no
longer shares bring its cells back down within a few sightings. A camera's
neighbourhood region with another is its cells above the threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class NeighbourhoodConfig:
    cell: int = 64  # px, square
    hit: float = 0.85  # log-odds added by a shared sighting
    miss: float = -0.5  # log-odds added by an unshared one
    prior: float = -2.0  # start: no neighbour (p = 0.12)
    clamp: float = 3.0  # |log-odds| at most this (p within 0.047..0.953)
    threshold: float = 0.6  # a cell above this probability is a neighbourhood region cell
    window: float = 0.25  # s: sightings this close in time are simultaneous


def logit(p: float) -> float:
    return math.log(p / (1.0 - p))


class NeighbourhoodMap:
    """One camera's per-cell neighbourhood log-odds with every other camera."""

    def __init__(self, width: int, height: int, cfg: NeighbourhoodConfig | None = None) -> None:
        self.cfg = cfg or NeighbourhoodConfig()
        self.cols = max(1, math.ceil(width / self.cfg.cell))
        self.rows = max(1, math.ceil(height / self.cfg.cell))
        self.logodds: dict[str, np.ndarray] = {}

    def cell_of(self, u: float, v: float) -> tuple[int, int]:
        c = min(self.cols - 1, max(0, int(u // self.cfg.cell)))
        r = min(self.rows - 1, max(0, int(v // self.cfg.cell)))
        return c, r

    def cell_centre(self, cell: tuple[int, int]) -> tuple[float, float]:
        return (cell[0] + 0.5) * self.cfg.cell, (cell[1] + 0.5) * self.cfg.cell

    def know(self, other: str) -> np.ndarray:
        if other not in self.logodds:
            self.logodds[other] = np.full((self.rows, self.cols), self.cfg.prior)
        return self.logodds[other]

    def update(self, other: str, cell: tuple[int, int], shared: bool) -> None:
        """One sighting of ours in `cell`: did `other` see the same robot at the same time?"""
        grid = self.know(other)
        c, r = cell
        grid[r, c] = float(np.clip(grid[r, c] + (self.cfg.hit if shared else self.cfg.miss),
                                   -self.cfg.clamp, self.cfg.clamp))

    def probability(self, other: str) -> np.ndarray:
        return 1.0 / (1.0 + np.exp(-self.know(other)))

    def region(self, other: str) -> list[tuple[int, int]]:
        """Cells (col, row) of the neighbourhood region with `other`."""
        rows, cols = np.nonzero(self.probability(other) > self.cfg.threshold)
        return [(int(c), int(r)) for r, c in zip(rows, cols)]

    def neighbours(self) -> list[str]:
        return sorted(o for o in self.logodds if self.region(o))

    def region_centre(self, other: str) -> tuple[float, float] | None:
        """Probability-weighted centre (px) of the region shared with `other`; None when not a neighbour."""
        cells = self.region(other)
        if not cells:
            return None
        p = self.probability(other)
        w = np.array([p[r, c] for c, r in cells])
        pts = np.array([self.cell_centre(cell) for cell in cells])
        return tuple((pts * w[:, None]).sum(axis=0) / w.sum())
