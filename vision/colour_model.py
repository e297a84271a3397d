"""A target colour model that knows the background: object against surrounding-ring histograms.

Why: a fixed colour class (a threshold box in one colour space) learnt from
a box on a real image matches carpet, road or skin elsewhere in the frame.
Comparing the object's colour histogram with its surroundings' (Staple,
Bertinetto et al. CVPR 2016; DAT, Possegger et al. CVPR 2015) gives each
pixel the probability that it belongs to the object rather than to what is
around it, so colours shared with the background count for little.

Histograms: 16 bins a channel over BGR (16^3 joint bins; Staple uses 32,
which here scored no better on the development sequences and costs 8x the
memory and blending time),
updated online at `learning_rate`. Known distractors (regions near the
target that look like it, found by the tracker) are added to the background
histogram with `distractor_weight`, pushing their colours down.
"""

from __future__ import annotations

import cv2
import numpy as np

from vision.types import Rect

BINS = 16
_SHIFT = 4  # 256 / 16
_EPS = 1e-6
_SEEN = 1e-3  # an object histogram share above this: a colour of the object
_PRIOR = 1e-5
_NEAR = 0.5  # the confidence's credit for a colour one bin from one the object showed (a lighting shift)
_JOINT = np.array([[BINS * BINS, BINS, 1]], np.float32)  # B, G, R bits -> joint bin  # per bin, of histograms that sum to 1: far below any colour actually seen


# _near's kernels: one bin either way along R; along G (BINS apart) and B (rows) at once
_ALONG_R = np.ones((1, 3), np.uint8)
_ALONG_GB = np.zeros((3, 2 * BINS + 1), np.uint8)
_ALONG_GB[:, ::BINS] = 1


def _near(seen: np.ndarray) -> np.ndarray:
    """The joint bins of `seen` (BINS^3 bools) and their neighbours up to one bin away in each channel (a
    3 x 3 x 3 dilation): where a one-coloured target lands when the light changes a little (a rendered
    ball lit 2.6 % brighter moves from G bin 6, R bin 14 to 7 and 15)."""
    # separable: along R in rows of BINS, then along G (a step of BINS) and B (a row) in one kernel; the
    # dilation's border adds nothing, as a shift past a channel's end should not
    m = cv2.dilate(seen.view(np.uint8).reshape(BINS * BINS, BINS), _ALONG_R)
    return cv2.dilate(m.reshape(BINS, BINS * BINS), _ALONG_GB).reshape(-1).view(bool)


def bin_index(patch_bgr: np.ndarray) -> np.ndarray:
    """Joint histogram bin of every pixel of a uint8 BGR patch (H, W) int32."""
    # each channel's top bits, weighted into one joint index by OpenCV's per-pixel channel mix (exact in
    # 16-bit integers: at most 15 * 256 + 15 * 16 + 15 = 4095), half the cost of numpy shifts and ors
    q = (np.ascontiguousarray(patch_bgr) >> _SHIFT).astype(np.uint16)
    return cv2.transform(q, _JOINT).astype(np.int32)


def _hist(idx: np.ndarray, mask: np.ndarray) -> np.ndarray:
    sel = idx[mask]
    h = np.bincount(sel.ravel(), minlength=BINS ** 3).astype(np.float32)
    return h / max(1.0, float(sel.size))


def _hists(idx: np.ndarray, fg_mask: np.ndarray, bg_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The normalised histograms of the pixels under two masks (they may overlap): one count of the
    selected bins per mask, which costs less than one pass over four times the bins (counts, summing to
    the sums of integers, are exact either way)."""
    fg = np.bincount(idx[fg_mask], minlength=BINS ** 3).astype(np.float32)
    bg = np.bincount(idx[bg_mask], minlength=BINS ** 3).astype(np.float32)
    return fg / max(1.0, float(fg.sum())), bg / max(1.0, float(bg.sum()))


class ColourModel:
    """Per-target object and background histograms; `likelihood` is P(object | colour) per pixel."""

    def __init__(self, learning_rate: float = 0.04, distractor_weight: float = 1.0) -> None:
        self.learning_rate = learning_rate
        self.distractor_weight = distractor_weight
        self.fg: np.ndarray | None = None
        self.bg: np.ndarray | None = None
        self._lut: np.ndarray | None = None
        self._lut_seen: np.ndarray | None = None
        self._binned: tuple[np.ndarray, np.ndarray] | None = None  # the last patch and its bins

    def _bins(self, patch_bgr: np.ndarray) -> np.ndarray:
        """Bins of a patch, kept for the last one: the tracker back-projects a window and then learns
        from the very same array (patches are never written to after they are cut)."""
        if self._binned is not None and self._binned[0] is patch_bgr:
            return self._binned[1]
        idx = bin_index(patch_bgr)
        self._binned = (patch_bgr, idx)
        return idx

    @property
    def ready(self) -> bool:
        return self._lut is not None

    def learn(self, patch_bgr: np.ndarray, fg_mask: np.ndarray, bg_mask: np.ndarray,
              distractor_mask: np.ndarray | None = None, rate: float | None = None) -> None:
        """Blend in the histograms of the object pixels (`fg_mask`) and the surroundings (`bg_mask`).

        The first call sets them; later calls blend at `rate` (default the
        model's learning rate). Distractor pixels join the background.
        """
        idx = self._bins(patch_bgr)
        fg, bg = _hists(idx, fg_mask, bg_mask)
        if distractor_mask is not None and distractor_mask.any():
            bg = bg + self.distractor_weight * _hist(idx, distractor_mask)
        if self.fg is None or self.bg is None:
            self.fg, self.bg = fg, bg
        else:
            r = self.learning_rate if rate is None else rate
            self.fg = (1.0 - r) * self.fg + r * fg
            self.bg = (1.0 - r) * self.bg + r * bg
        # A colour seen in neither (new light on the target, say) is as likely object as not.
        self._lut = ((self.fg + _PRIOR) / (self.fg + self.bg + 2 * _PRIOR)).astype(np.float32)
        seen = self.fg > _SEEN
        credit = _near(seen).astype(np.float32)  # 1, _NEAR or 0 a bin (exact products: same as in double)
        credit *= _NEAR
        credit[seen] = 1.0
        self._lut_seen = self._lut * credit

    def likelihood(self, patch_bgr: np.ndarray) -> np.ndarray:
        """P(object | colour) per pixel, float32 (H, W) in 0..1 (back-projection)."""
        if self._lut is None:
            raise RuntimeError("colour model: likelihood asked before anything was learnt")
        return self._lut.take(self._bins(patch_bgr))  # take: a quarter of fancy indexing's cost here

    def seen_likelihood(self, patch_bgr: np.ndarray, region: tuple[int, int, int, int] | None = None) -> np.ndarray:
        """P(object | colour) per pixel of `region` (x0, y0, x1, y1; default all) of the patch, 0 for a
        colour the object has not shown (above `_SEEN` of its histogram) nor one next to such a colour
        (those count `_NEAR` of it): the evidence *for* the target, where `likelihood` gives a colour new
        to both histograms even odds."""
        if self._lut_seen is None:
            raise RuntimeError("colour model: likelihood asked before anything was learnt")
        idx = self._bins(patch_bgr)
        if region is not None:
            x0, y0, x1, y1 = region
            idx = idx[y0:y1, x0:x1]
        return self._lut_seen.take(idx)

    def similarity(self, patch_bgr: np.ndarray, mask: np.ndarray) -> float:
        """Bhattacharyya coefficient (0..1) between the object histogram and the pixels under `mask`."""
        if self.fg is None:
            return 0.0
        h = _hist(bin_index(patch_bgr), mask)
        return float(np.sqrt(h * self.fg).sum())

    def frame_share(self, image_bgr: np.ndarray, exclude: tuple[int, int, int, int], threshold: float = 0.5,
                    step: int = 8) -> float:
        """Share of the frame outside `exclude` (x, y, w, h) whose pixels the model calls object.

        Measured on every `step`-th pixel; a large share means the model will
        find the target everywhere (the `--init` and `robot colours` warning).
        """
        sub = image_bgr[::step, ::step]
        idx = bin_index(sub)
        assert self._lut is not None and self.fg is not None
        # a colour the object has (and at least even odds): one never seen on it does not count
        lik = np.where(self.fg[idx] > _SEEN, self._lut[idx], 0.0)
        keep = np.ones(lik.shape, bool)
        x, y, w, h = exclude
        keep[max(0, y // step):(y + h + step - 1) // step, max(0, x // step):(x + w + step - 1) // step] = False
        n = int(keep.sum())
        return float((lik[keep] >= threshold).sum()) / n if n else 0.0


def learn_from_box(image_bgr: np.ndarray, box: Rect, padding: float = 1.0, inner: float = 0.2) -> ColourModel:
    """A colour model from a box drawn round the target: the box's core against the ring round it.

    The ring reaches `padding` times the box's mean side beyond each edge
    (clipped to the image), as the tracker's search window does; the object
    histogram skips `inner` of the mean side inside the box's edge, where a
    drawn box holds background.
    """
    H, W = image_bgr.shape[:2]
    b = box.clip(W, H)
    if b.empty:
        raise ValueError(f"colour model: box {box.x},{box.y},{box.w},{box.h} lies outside the {W}x{H} image")
    avg = (b.w + b.h) / 2.0
    pad = int(round(padding * avg))
    win = Rect(b.x - pad, b.y - pad, b.w + 2 * pad, b.h + 2 * pad).clip(W, H)
    patch = image_bgr[win.y:win.y + win.h, win.x:win.x + win.w]
    ys, xs = np.mgrid[win.y:win.y + win.h, win.x:win.x + win.w]
    inside = (xs >= b.x) & (xs < b.x + b.w) & (ys >= b.y) & (ys < b.y + b.h)
    m = int(round(inner * avg / 2.0))
    core = (xs >= b.x + m) & (xs < b.x + b.w - m) & (ys >= b.y + m) & (ys < b.y + b.h - m)
    model = ColourModel()
    model.learn(patch, core if core.any() else inside, ~inside if (~inside).any() else inside)
    return model
