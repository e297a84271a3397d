"""Let an HSV colour class's hue window follow the followed target's measured hue, within a bound.

Why: a camera's auto white balance (grey world) shifts every hue in the frame
when one colour fills much of it, e.g. a shirt seen up close (pwm world 13:
hue 115 -> 109 at 0.45 m, outside a +-5 class), and the near target is lost
in plain sight. A real camera does the same. So while the followed target is
tracked with confidence, the class's hue centre moves a share of the way to
the hue measured on the target's own blob each frame, never more than
`max_drift` from the configured centre; while the target is not tracked it
goes back to the configured centre. Saturation and value windows are not
moved, nor classes in other spaces (their channels scale with the light and
are handled by their own tolerances).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from core.schema import check_bounds, spec
from vision.colour import HUE_PERIOD, ColourClassConfig, pixels_in_space
from vision.types import Rect

log = logging.getLogger(__name__)

_MIN_PIXELS = 20  # fewer in-class pixels than this in the blob's box: too few to measure a hue on


@dataclass(frozen=True)
class HueFollowConfig:
    """`perception.target.hue_follow`: how far and how fast an HSV class's hue follows the followed target."""

    max_drift: float = spec(0.0, ge=0.0, le=30.0, doc="largest shift of an hsv class's hue centre from its configured "
                            "centre, following the followed target's measured hue (auto white balance moves it when "
                            "the target fills the frame); 0: off", unit="hue (0-179)")
    rate: float = spec(0.1, gt=0.0, le=1.0, doc="share of the gap to the measured hue taken per confidently tracked frame")
    settle: float = spec(0.05, gt=0.0, le=1.0, doc="share of the shift given back per frame the target is not "
                         "confidently tracked (back to the configured centre)")

    def __post_init__(self) -> None:
        check_bounds(self)


def _wrap(d: np.ndarray | float) -> np.ndarray | float:
    """Hue difference folded into [-90, 90)."""
    return (np.asarray(d) + HUE_PERIOD / 2) % HUE_PERIOD - HUE_PERIOD / 2


class HueFollower:
    """Per hsv class, the current hue shift; `update` once a frame, `classes` the shifted classes."""

    def __init__(self, classes: Sequence[ColourClassConfig], cfg: HueFollowConfig) -> None:
        self.cfg = cfg
        self.configured = list(classes)
        self.shift: dict[str, float] = {c.name: 0.0 for c in self.configured if c.space == "hsv"}
        self._applied: dict[str, float] = dict(self.shift)

    @property
    def enabled(self) -> bool:
        return self.cfg.max_drift > 0.0 and bool(self.shift)

    def measure(self, image_bgr: np.ndarray, box: Rect, cls: ColourClassConfig) -> float | None:
        """Median hue offset (from the configured centre) of the class-like pixels in `box`, or None.

        Pixels count when their saturation and value lie in the class and
        their hue within the bound round the configured centre, widened by
        the class's hue tolerance (so the measurement can see past the
        current window, but not past what the bound allows).
        """
        h, w = image_bgr.shape[:2]
        b = box.clip(w, h)
        if b.empty:
            return None
        px = pixels_in_space(image_bgr[b.y:b.y + b.h, b.x:b.x + b.w].reshape(-1, 3), "hsv")
        c, lo, hi = cls.centre, cls.lower, cls.upper
        ok = np.ones(len(px), bool)
        for i in (1, 2):
            ok &= (px[:, i] >= c[i] - lo[i]) & (px[:, i] <= c[i] + hi[i])
        d = _wrap(px[:, 0] - c[0])
        reach = self.cfg.max_drift
        ok &= (d >= -(reach + lo[0])) & (d <= reach + hi[0])
        if int(ok.sum()) < _MIN_PIXELS:
            return None
        return float(np.median(d[ok]))

    def update(self, image_bgr: np.ndarray, box: Rect | None) -> bool:
        """One frame: `box` is the confidently tracked target's blob box, None when there is none.

        Returns whether the shifted classes changed enough (half a hue step)
        to be worth re-building the segmenter.
        """
        if not self.enabled:
            return False
        for cls in self.configured:
            if cls.name not in self.shift:
                continue
            s = self.shift[cls.name]
            m = self.measure(image_bgr, box, cls) if box is not None else None
            if m is None:
                s -= self.cfg.settle * s
                if abs(s) < 0.25:  # back at the configured centre (within a quarter of a hue step)
                    s = 0.0
            else:
                goal = min(self.cfg.max_drift, max(-self.cfg.max_drift, m))
                s += self.cfg.rate * (goal - s)
            self.shift[cls.name] = s
        changed = any(abs(self.shift[k] - self._applied[k]) >= 0.5 or (self._applied[k] and not self.shift[k])
                      for k in self.shift)
        if changed:
            self._applied = dict(self.shift)
            log.debug("hue follow: shifts %s", {k: round(v, 1) for k, v in self.shift.items()})
        return changed

    def classes(self) -> list[ColourClassConfig]:
        """The configured classes with each hsv class's hue centre moved by its applied shift."""
        out = []
        for c in self.configured:
            s = self._applied.get(c.name, 0.0)
            if s:
                centre = list(c.centre)
                centre[0] = float((centre[0] + s) % HUE_PERIOD)
                c = replace(c, centre=centre)
            out.append(c)
        return out
