"""Colour classes in four colour spaces, and a segmenter that finds all of them in one call.

A colour class is seed 000's definition: a centre per channel and two
tolerances per channel (how far below and how far above the centre a pixel
may lie). Classes may overlap; a pixel can belong to several. Spaces, all in
OpenCV's 8-bit conventions so numbers read off any OpenCV tool carry over:

- ``rgb``: R, G, B in 0-255 (centre given in R, G, B order, not OpenCV's BGR).
- ``lab``: CIE L*a*b* (seed 001) as OpenCV stores it: L = L* x 255/100,
  a = a* + 128, b = b* + 128, each 0-255.
- ``yuv``: U and V only, luminance ignored (seed 002): seed 002's eq. (1),
  U = -0.169 R - 0.331 G + 0.5 B + 128, V = 0.5 R - 0.419 G - 0.081 B + 128,
  which is BT.601 Cb, Cr (OpenCV's COLOR_BGR2YCrCb); each 0-255. Two numbers.
- ``hsv``: H in 0-179 (degrees / 2), S and V in 0-255 (seed 004). Hue wraps:
  a class centred at 178 with tolerance 5 matches hue 2.

Speed: per class, one `cv2.inRange` on the converted window (hue wrap-around
as two ranges); when a space holds many classes (>= `LUT_MIN_CLASSES`), seed
000's trick: per-channel bitmask lookup tables ANDed together give up to 8
classes per pass. Measured on 640x480 (2-core box): inRange 0.27 ms per class,
one LUT pass + AND 1.0 ms for up to 8 classes plus 0.15 ms per class to pull
its mask out, so the LUT only wins for many classes. Scratch buffers are kept
between frames (no new full-frame arrays after warm-up).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Literal, Sequence

import cv2
import numpy as np

from core.schema import field_meta
from vision.types import Rect

log = logging.getLogger(__name__)

ColourSpace = Literal["rgb", "lab", "yuv", "hsv"]
SPACES: tuple[str, ...] = ("rgb", "lab", "yuv", "hsv")
CHANNELS: dict[str, tuple[str, ...]] = {
    "rgb": ("R", "G", "B"), "lab": ("L", "a", "b"), "yuv": ("U", "V"), "hsv": ("H", "S", "V")}
HUE_PERIOD = 180  # OpenCV 8-bit hue: degrees / 2
LUT_MIN_CLASSES = 6  # from the timings in the module docstring


def channel_max(space: str, channel: int) -> int:
    """Largest value of `channel` in `space` (179 for hue, else 255)."""
    return HUE_PERIOD - 1 if (space == "hsv" and channel == 0) else 255


@dataclass
class ColourClassConfig:
    """One target colour: `centre` and the tolerances `lower` (below) and `upper` (above) per channel.

    Channels in the order of `CHANNELS[space]` (see the module docstring for
    units): three numbers, two for ``yuv`` (U, V). A pixel is in the class
    when centre - lower <= value <= centre + upper on every channel (hue
    modulo 180).
    """

    name: str = field(metadata=field_meta("label given to this colour's blobs"))
    space: ColourSpace = field(default="lab", metadata=field_meta("rgb, lab, yuv (U,V only) or hsv; OpenCV 8-bit units"))
    centre: list[float] = field(default_factory=lambda: [128.0, 128.0, 128.0],
                                metadata=field_meta("centre per channel (3 numbers; 2 for yuv)"))
    lower: list[float] = field(default_factory=lambda: [20.0, 20.0, 20.0],
                               metadata=field_meta("tolerance below the centre per channel, >= 0"))
    upper: list[float] = field(default_factory=lambda: [20.0, 20.0, 20.0],
                               metadata=field_meta("tolerance above the centre per channel, >= 0"))

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError("colour class name: expected a non-empty string")
        if self.space not in SPACES:
            raise ValueError(f"colour class {self.name!r}: space {self.space!r}, expected one of {', '.join(SPACES)}")
        n = len(CHANNELS[self.space])
        for key in ("centre", "lower", "upper"):
            vals = getattr(self, key)
            if len(vals) != n:
                raise ValueError(f"colour class {self.name!r}: {key} has {len(vals)} numbers, expected {n} "
                                 f"({', '.join(CHANNELS[self.space])}) for space {self.space}")
            for i, v in enumerate(vals):
                if not np.isfinite(v):
                    raise ValueError(f"colour class {self.name!r}: {key}[{i}] is not a finite number")
        for i, v in enumerate(self.centre):
            hue = self.space == "hsv" and i == 0
            top = channel_max(self.space, i)
            if not (0 <= v < HUE_PERIOD if hue else 0 <= v <= top):
                want = f"0 <= H < {HUE_PERIOD} (hue wraps)" if hue else f"0..{top}"
                raise ValueError(f"colour class {self.name!r}: centre[{i}] ({CHANNELS[self.space][i]}) = {v}, "
                                 f"expected {want} in OpenCV 8-bit {self.space}")
        for key in ("lower", "upper"):
            for i, v in enumerate(getattr(self, key)):
                if v < 0:
                    raise ValueError(f"colour class {self.name!r}: {key}[{i}] = {v}, expected a tolerance >= 0")

    def ranges(self) -> list[list[tuple[int, int]]]:
        """Inclusive integer intervals per channel; hue may give two (wrap-around), others one."""
        out = []
        for i, (c, lo, hi) in enumerate(zip(self.centre, self.lower, self.upper)):
            a, b = int(np.ceil(c - lo - 1e-9)), int(np.floor(c + hi + 1e-9))
            if self.space == "hsv" and i == 0:
                if b - a + 1 >= HUE_PERIOD:
                    out.append([(0, HUE_PERIOD - 1)])
                elif a < 0:
                    out.append([(0, b), (a + HUE_PERIOD, HUE_PERIOD - 1)])
                elif b > HUE_PERIOD - 1:
                    out.append([(a, HUE_PERIOD - 1), (0, b - HUE_PERIOD)])
                else:
                    out.append([(a, b)])
            else:
                out.append([(max(0, a), min(255, b))])
        return out

    def contains(self, pixel: Sequence[float]) -> bool:
        """Whether one pixel, already in this class's space and channel order, is in the class."""
        for i, rs in enumerate(self.ranges()):
            v = int(round(pixel[i]))
            if not any(a <= v <= b for a, b in rs):
                return False
        return True


def convert(image_bgr: np.ndarray, space: str, dst: np.ndarray | None = None) -> np.ndarray:
    """BGR uint8 to `space`, channels in the order of `CHANNELS[space]` except rgb, which stays BGR.

    yuv returns the YCrCb image (Y, Cr=V, Cb=U); callers index U, V through `space_channel_index`.
    """
    if space == "rgb":
        return image_bgr
    code = {"lab": cv2.COLOR_BGR2Lab, "hsv": cv2.COLOR_BGR2HSV, "yuv": cv2.COLOR_BGR2YCrCb}[space]
    if dst is None:
        return cv2.cvtColor(image_bgr, code)
    return cv2.cvtColor(image_bgr, code, dst=dst)


def space_channel_index(space: str) -> tuple[int, ...]:
    """Which plane of `convert`'s output holds each of the class's channels."""
    return {"rgb": (2, 1, 0), "lab": (0, 1, 2), "hsv": (0, 1, 2), "yuv": (2, 1)}[space]


def pixels_in_space(image_bgr: np.ndarray, space: str) -> np.ndarray:
    """N x C float array of the image's pixels in `space`, in the class's channel order (for learning)."""
    img = np.ascontiguousarray(image_bgr.reshape(-1, 1, 3))
    conv = convert(img, space).reshape(-1, 3)
    return conv[:, list(space_channel_index(space))].astype(np.float64)


class _Scratch:
    """Grow-only flat buffers handed out as contiguous views of the wanted shape."""

    def __init__(self) -> None:
        self._bufs: dict[str, np.ndarray] = {}

    def get(self, key: str, shape: tuple[int, ...], dtype: type = np.uint8) -> np.ndarray:
        n = math.prod(shape)  # (numpy's prod costs more than the buffer lookup itself)
        buf = self._bufs.get(key)
        if buf is None or buf.size < n or buf.dtype != np.dtype(dtype):
            buf = np.empty(max(n, 1), dtype)
            self._bufs[key] = buf
        return buf[:n].reshape(shape)


class ColourSegmenter:
    """Turns a BGR frame (or a window of it) into one binary mask per colour class.

    Build once per configuration; call `masks` every frame. The masks returned
    are views into scratch buffers, valid until the next call.
    """

    def __init__(self, classes: Sequence[ColourClassConfig], method: Literal["auto", "inrange", "lut"] = "auto") -> None:
        names = [c.name for c in classes]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"colour classes: duplicate name(s) {', '.join(sorted(dup))}")
        if method not in ("auto", "inrange", "lut"):
            raise ValueError(f"colour segmenter method {method!r}, expected auto, inrange or lut")
        self.classes = list(classes)
        self._scratch = _Scratch()
        self._groups: list[tuple[str, list[int], bool]] = []  # (space, class indices, use LUT)
        for space in SPACES:
            idx = [i for i, c in enumerate(self.classes) if c.space == space]
            for k in range(0, len(idx), 8):
                chunk = idx[k:k + 8]
                use_lut = method == "lut" or (method == "auto" and len(chunk) >= LUT_MIN_CLASSES)
                self._groups.append((space, chunk, use_lut))
        self._luts: dict[int, np.ndarray] = {}
        for gi, (space, chunk, use_lut) in enumerate(self._groups):
            if use_lut:
                self._luts[gi] = self._build_lut(space, chunk)
        self._bounds = [self._inrange_bounds(c) for c in self.classes]

    @property
    def names(self) -> list[str]:
        return [c.name for c in self.classes]

    def _build_lut(self, space: str, chunk: list[int]) -> np.ndarray:
        """1 x 256 x 3 uint8: bit k of plane p set where class chunk[k] accepts that value on plane p."""
        lut = np.zeros((1, 256, 3), np.uint8)
        planes = space_channel_index(space)
        for p in range(3):
            if p not in planes:
                lut[0, :, p] = 0xFF  # ignored plane (yuv's Y) accepts everything
        for k, ci in enumerate(chunk):
            rs = self.classes[ci].ranges()
            for ch, plane in enumerate(planes):
                for a, b in rs[ch]:
                    lut[0, a:b + 1, plane] |= np.uint8(1 << k)
        return lut

    def _inrange_bounds(self, c: ColourClassConfig) -> list[tuple[tuple[int, int, int], tuple[int, int, int]]]:
        """One (lower, upper) plane triple per inRange call; two when the hue wraps."""
        planes = space_channel_index(c.space)
        rs = c.ranges()
        combos: list[list[tuple[int, int]]] = [[(0, 255)] * 3]
        for ch, plane in enumerate(planes):
            new = []
            for combo in combos:
                for a, b in rs[ch]:
                    cc = list(combo)
                    cc[plane] = (a, b)
                    new.append(cc)
            combos = new
        return [(tuple(a for a, _ in cb), tuple(b for _, b in cb)) for cb in combos]  # type: ignore[misc]

    def masks(self, image_bgr: np.ndarray, window: Rect | None = None) -> tuple[Rect, dict[str, np.ndarray]]:
        """Masks (255 = in class) for every class over `window` (clipped; None = whole frame).

        Returns the clipped window and the masks, whose pixel (0, 0) is the
        window's top-left corner.
        """
        if image_bgr.ndim != 3 or image_bgr.shape[2] != 3 or image_bgr.dtype != np.uint8:
            raise ValueError(f"colour segmenter: expected a BGR uint8 H x W x 3 image, got {image_bgr.dtype} "
                             f"{image_bgr.shape}")
        h, w = image_bgr.shape[:2]
        win = Rect(0, 0, w, h) if window is None else window.clip(w, h)
        out: dict[str, np.ndarray] = {}
        if win.empty:
            return win, {c.name: np.zeros((0, 0), np.uint8) for c in self.classes}
        roi = image_bgr[win.y:win.y + win.h, win.x:win.x + win.w]
        shape = (win.h, win.w)
        converted: dict[str, np.ndarray] = {}
        for gi, (space, chunk, use_lut) in enumerate(self._groups):
            if space not in converted:
                dst = None if space == "rgb" else self._scratch.get("conv_" + space, shape + (3,))
                converted[space] = convert(roi, space, dst)
            conv = converted[space]
            if use_lut:
                bits3 = cv2.LUT(conv, self._luts[gi], dst=self._scratch.get("bits3", shape + (3,)))
                bits = self._scratch.get("bits", shape)
                np.bitwise_and(bits3[..., 0], bits3[..., 1], out=bits)
                np.bitwise_and(bits, bits3[..., 2], out=bits)
                for k, ci in enumerate(chunk):
                    m = self._scratch.get("mask%d" % ci, shape)
                    cv2.compare(cv2.bitwise_and(bits, 1 << k, dst=self._scratch.get("tmp", shape)), 0, cv2.CMP_NE, dst=m)
                    out[self.classes[ci].name] = m
            else:
                for ci in chunk:
                    m = self._scratch.get("mask%d" % ci, shape)
                    bounds = self._bounds[ci]
                    cv2.inRange(conv, bounds[0][0], bounds[0][1], dst=m)
                    for lo, hi in bounds[1:]:
                        extra = cv2.inRange(conv, lo, hi, dst=self._scratch.get("tmp", shape))
                        cv2.bitwise_or(m, extra, dst=m)
                    out[self.classes[ci].name] = m
        return win, out
