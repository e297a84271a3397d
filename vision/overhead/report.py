"""What the tracker says about one car in one frame: the stream's and the CSV's record."""

from __future__ import annotations

import math
from dataclasses import dataclass

# The stream's and the offline file's columns, in order (a contract: extend, never rename).
COLUMNS = ("name", "t", "x", "y", "heading", "vx", "vy", "seen")


@dataclass(frozen=True)
class CarReport:
    """Table metres, radians (counter-clockwise from the table's +x), m/s; not seen -> NaN numbers."""

    name: str
    t: float
    x: float
    y: float
    heading: float
    vx: float
    vy: float
    seen: bool

    def as_dict(self) -> dict:
        """JSON-ready: NaN becomes None (JSON has no NaN)."""
        out: dict = {}
        for k in COLUMNS:
            v = getattr(self, k)
            out[k] = None if isinstance(v, float) and math.isnan(v) else v
        return out

    def csv_row(self) -> list[str]:
        """CSV cells: numbers with fixed precision, NaN as an empty cell, seen as 1/0."""
        cells = [self.name, f"{self.t:.4f}"]
        for v in (self.x, self.y, self.heading, self.vx, self.vy):
            cells.append("" if math.isnan(v) else f"{v:.5f}")
        cells.append("1" if self.seen else "0")
        return cells

    @classmethod
    def unseen(cls, name: str, t: float) -> "CarReport":
        nan = math.nan
        return cls(name, t, nan, nan, nan, nan, nan, False)
