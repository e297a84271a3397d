"""A marker's layout and its model patterns: every chain code and colour sequence of 2-4 of its strips.

Seed 004, section 5.4.2: the marker's strips are points; a sequence of them is
coded by the displacement from each to the next, in the strips' own axes
(0 right, 1 up, 2 left, 3 down), which makes the code independent of the
marker's rotation in the image. The model holds every sequence of 2, 3 and 4
strips whose steps are along a strip's axis (collinear pair) or across it
(side pair); a diagonal step has no code and is left out.

Layout: `rows` front to back, each row left to right, one colour letter per
strip (e.g. [["R", "R"], ["B", "B"]]). Strips lie along the robot's forward
axis; strips in a column are collinear with centres two strip lengths apart;
the two columns are `side_spacing` strip lengths apart (within one length).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

RIGHT, UP, LEFT, DOWN = 0, 1, 2, 3


@dataclass(frozen=True)
class MarkerModel:
    """One robot's marker: its name, colour layout, and strip size (metres) and height above the floor."""

    name: str
    rows: tuple[tuple[str, ...], ...]
    strip_length: float = 0.24
    strip_width: float = 0.04
    side_spacing: float = 0.8  # strip lengths between column centres
    height: float = 0.45  # marker plane above the floor, m
    points: tuple[tuple[float, float], ...] = field(init=False)  # (right, forward) in strip lengths
    colours: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        if not self.rows or any(len(r) != len(self.rows[0]) for r in self.rows):
            raise ValueError(f"marker {self.name}: rows must be a non-empty rectangle of colours, got {self.rows}")
        n_rows, n_cols = len(self.rows), len(self.rows[0])
        if n_rows * n_cols > 4 or n_rows * n_cols < 2:
            raise ValueError(f"marker {self.name}: 2-4 strips expected, got {n_rows * n_cols}")
        pts, cols = [], []
        for r, row in enumerate(self.rows):
            for c, colour in enumerate(row):
                pts.append(((c - (n_cols - 1) / 2.0) * self.side_spacing, ((n_rows - 1) / 2.0 - r) * 2.0))
                cols.append(colour)
        object.__setattr__(self, "points", tuple(pts))
        object.__setattr__(self, "colours", tuple(cols))

    @property
    def aspect(self) -> float:
        return self.strip_length / self.strip_width

    def is_front(self, index: int) -> bool:
        """True for strips in the front row (index into `points`)."""
        return self.points[index][1] > 0


def step_code(du: float, dv: float, diagonal: float = 0.25) -> int | None:
    """Chain code of a displacement (du right, dv up, in the strips' axes); None when it is diagonal."""
    a, b = abs(du), abs(dv)
    big = max(a, b)
    if big == 0.0 or min(a, b) > diagonal * big:
        return None
    if b >= a:
        return UP if dv > 0 else DOWN
    return RIGHT if du > 0 else LEFT


@dataclass(frozen=True)
class ModelPattern:
    robot: str
    strips: tuple[int, ...]  # indices into the marker's points, in sequence order


def model_patterns(markers: list[MarkerModel]) -> dict[tuple[tuple[int, ...], tuple[str, ...]], list[ModelPattern]]:
    """(chain code, colours) -> the model sequences with that code, for every marker."""
    table: dict[tuple[tuple[int, ...], tuple[str, ...]], list[ModelPattern]] = {}
    for m in markers:
        for n in range(2, len(m.points) + 1):
            for seq in itertools.permutations(range(len(m.points)), n):
                codes = []
                for a, b in zip(seq, seq[1:]):
                    code = step_code(m.points[b][0] - m.points[a][0], m.points[b][1] - m.points[a][1])
                    if code is None:
                        break
                    codes.append(code)
                else:
                    key = (tuple(codes), tuple(m.colours[i] for i in seq))
                    table.setdefault(key, []).append(ModelPattern(m.name, seq))
    return table
