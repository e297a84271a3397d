"""Is a candidate at the height the target is? Ground-plane geometry from the camera's mount and the blob's rows.

Why: a colour class alone cannot tell a person's shirt from a box of the
same hue on the floor (pwm world 9: the box was taken at the start and the
person never followed). The shirt is at a known height above the floor
(`perception.target.height`); the camera's lens height and tilt are the
robot config's `camera_mount`. A blob's top and bottom rows give the
elevations of its top and bottom edges; at the candidate's range (the
distance model's) they put its visible part between two heights above the
floor. When that span lies wholly below the target's lowest point or wholly
above its highest (by more than `height_margin`, for range error), the
candidate is not the target. A blob the frame's top or bottom edge cuts is
only judged by the edge it shows whole.
"""

from __future__ import annotations

import math

from core.types import Intrinsics
from vision.types import Rect


def visible_heights(box: Rect, rng: float, cam: Intrinsics, lens_height: float,
                    tilt: float) -> tuple[float, float]:
    """(lowest, highest) height above the floor (m) of a blob `box` at horizontal range `rng` (m).

    `tilt` (rad, positive up) is the camera's total tilt at capture (the
    mount's and a head's). Rows are pixel edges: the box's top edge is row
    `box.y`, its bottom edge `box.y + box.h`.
    """
    top = tilt + math.atan((cam.cy - box.y) / cam.fy)
    bottom = tilt + math.atan((cam.cy - (box.y + box.h)) / cam.fy)
    return lens_height + rng * math.tan(bottom), lens_height + rng * math.tan(top)


def height_consistent(box: Rect, rng: float | None, cam: Intrinsics, lens_height: float, tilt: float,
                      span: tuple[float, float], margin: float) -> bool:
    """Whether a blob at range `rng` can be part of a target spanning heights `span` (m) above the floor.

    True when nothing can be said (no range, an edge-cut blob's unseen side).
    """
    if rng is None or not math.isfinite(rng) or rng <= 0:
        return True
    low, high = visible_heights(box, rng, cam, lens_height, tilt)
    cut_top, cut_bottom = box.y <= 0, box.y + box.h >= cam.height
    if not cut_top and high < span[0] - margin:
        return False  # its top edge is below the target's lowest point: e.g. a box on the floor
    if not cut_bottom and low > span[1] + margin:
        return False  # its bottom edge is above the target's highest point: e.g. a poster high on a wall
    return True
