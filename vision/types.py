"""Vision's own value types: rectangles, detections, target estimates and the per-frame `Percept`.

The camera model vision needs is `core.types.Intrinsics`, the one type the
config, the drivers and the renderer use too. Pixel coordinates: x
right, y down, origin at the top-left pixel's centre. Angles in radians,
relative to the robot body (the camera head's pan/tilt at capture already
added): bearing positive to the left (REP-103), elevation positive up.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping


@dataclass(frozen=True)
class Rect:
    """An axis-aligned pixel box: x, y of the top-left corner, width, height."""

    x: int
    y: int
    w: int
    h: int

    @property
    def area(self) -> int:
        return max(0, self.w) * max(0, self.h)

    @property
    def centre(self) -> tuple[float, float]:
        return self.x + (self.w - 1) / 2.0, self.y + (self.h - 1) / 2.0

    def clip(self, width: int, height: int) -> "Rect":
        x0, y0 = max(0, self.x), max(0, self.y)
        x1, y1 = min(width, self.x + self.w), min(height, self.y + self.h)
        return Rect(x0, y0, max(0, x1 - x0), max(0, y1 - y0))

    def expand(self, fraction: float) -> "Rect":
        """Grow by `fraction` of the size on each side (0.1 = seed 000's 10 % margin)."""
        dx, dy = int(round(self.w * fraction)), int(round(self.h * fraction))
        return Rect(self.x - dx, self.y - dy, self.w + 2 * dx, self.h + 2 * dy)

    def shifted(self, dx: float, dy: float) -> "Rect":
        return Rect(int(round(self.x + dx)), int(round(self.y + dy)), self.w, self.h)

    def iou(self, other: "Rect") -> float:
        x0, y0 = max(self.x, other.x), max(self.y, other.y)
        x1, y1 = min(self.x + self.w, other.x + other.w), min(self.y + self.h, other.y + other.h)
        inter = max(0, x1 - x0) * max(0, y1 - y0)
        union = self.area + other.area - inter
        return inter / union if union > 0 else 0.0

    @property
    def empty(self) -> bool:
        return self.w <= 0 or self.h <= 0


@dataclass(frozen=True)
class Detection:
    """One blob found in one frame, before tracking."""

    box: Rect
    centroid: tuple[float, float]
    area: float  # pixels
    label: str = ""  # colour class or detector name
    fill: float = 1.0  # area / box area
    aspect: float = 1.0  # w / h of the box
    orientation: float = 0.0  # principal axis, rad
    circularity: float = 1.0
    score: float = 1.0  # detector's own confidence 0..1


@dataclass(frozen=True)
class TargetEstimate:
    """A tracked target as the behaviour sees it.

    `distance` is metres from the camera (None when no model applies);
    `age` is seconds since the track was born; `confidence` 0..1.
    """

    id: int
    box: Rect
    centroid: tuple[float, float]
    area: float
    bearing: float
    elevation: float
    distance: float | None
    confidence: float = 1.0
    age: float = 0.0
    label: str = ""
    predicted: bool = False  # True when not seen in this frame (coasting on the prediction)


@dataclass(frozen=True)
class Percept:
    """Everything vision says about one frame."""

    timestamp: float
    frame_seq: int = -1
    targets: tuple[TargetEstimate, ...] = ()
    followed_id: int | None = None
    ego_motion: bool = False
    search_window: Rect | None = None
    stage_times: Mapping[str, float] = field(default_factory=dict)  # seconds per stage
    pan: float = 0.0  # the camera head's pan at capture (rad): a target's bearing less this is its angle in the image
    tilt: float = 0.0

    @property
    def followed(self) -> TargetEstimate | None:
        """The target attention chose for the robot to follow, if any."""
        for t in self.targets:
            if t.id == self.followed_id:
                return t
        return None
