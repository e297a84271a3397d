"""The followed target's own model: a Staple-style tracker (correlation filter + colour model + DSST scale).

Why (issue 11): colour blobs from a threshold class merge with carpet or
road on real images, and their bounding boxes are then not the target. This
model is learnt from the target's box and its surroundings and carries the
target by appearance:

- a linear multi-channel correlation filter on HOG-like cells and grey
  (vision.cf_features), learnt in closed form (ridge regression in the
  Fourier domain) on a window of fixed template size: the window around the
  target is resized to about `template` x `template` px, so a step costs the
  same on a 128x96 or a 1280x720 frame;
- a colour model (vision.colour_model): object against surrounding-ring
  histograms, back-projected to a per-pixel likelihood and averaged over a
  box of the target's size into a second response map; the two are merged
  as Staple merges them: (1 - merge) * CF + merge * colour;
- a DSST scale filter (vision.scale_filter) at the new position.

The box is the model's: its centre and its scaled initial size (the aspect
stays the initial one), clipped to the image. The box a step reports takes
`extent_weight` of the colour extent's size measurement too (how far the
target's colours reach, vision.colour_extent; see `_note_extent`), which
only that box sees: the model's own scale stays the scale filter's.
Confidence is the CF
response's peak-to-sidelobe ratio scaled by `psr_full` and multiplied by a
colour factor (the model's object likelihood inside the box against the
ring), each against its own usual level. The filters learn every
`learn_every` confident frames at the compounded rate (sparse updates, as
ECO). The correlation filter learns the target at its own peak, not at
the merged position: the colour response's pull (a face's box drawn down
onto the neck, which is skin too) would otherwise be learnt into the
template and pull the next frame further (see `_learn`).
Below `lost` the model does not learn and the target is lost;
re-detection then evaluates the model at the last position, on rings of
windows around it and finally over the whole frame, a bounded number of
windows per frame, and re-locks only on a candidate whose confidence
reaches `relock` in two consecutive frames at about the same place, within
reach of where the target was last seen (see `_within_reach`). A PSR that
(with the colour score) collapses in one frame (an occluder arriving) is
lost at once (see `_fall`), so an occluder of the target's colours is not
learnt, and the re-lock after such a fall needs `recover` of the usual PSR,
which the occluder does not reach.
"""

from __future__ import annotations

import math
import dataclasses
from dataclasses import dataclass
from typing import Iterator, Sequence

import cv2
import numpy as np

from vision.cf_features import crop_resize, grey, hog_cells
from vision.colour_extent import ColourExtent
from vision.colour_model import ColourModel
from vision.config import ModelConfig
from vision.scale_filter import ScaleFilter
from vision.types import Rect

_KERNEL3 = np.ones((3, 3), np.uint8)
_MAX_CANDIDATES = 8  # outside windows verified per frame while lost
_RELOCK_INSIDE = 0.8  # share of its box a re-detected candidate must have inside the frame
_FINE = np.arange(-4, 5) / 8.0  # sub-cell offsets at which the peak is refined
# The filter learns at its own peak unless that lies more than this many cells from the merged one (then it
# has most likely locked on something else, and the merged position is the better teacher). On the six
# development sequences the two peaks are 0.12 cells apart at the median, 0.4 at the 99th percentile.
_OWN_PEAK_CELLS = 1.0
# The colour score's one-frame fall counts down to this share at most: light alone can cut it to a third in a
# frame (a one-coloured ball under drifting light crossing histogram bins, its PSR 0.77 of the last frame's),
# so a colour fall alone cannot say hidden; with the PSR's fall it does (tiger1's occluder: PSR 0.54, colour 0.44)
_COLOUR_FALL_FLOOR = 0.5
# A candidate window's object box counts as still the occluder when this share of its pixels is within this
# many grey levels (every channel) of the frame the PSR fell on (JPEG noise on a still real scene: a few levels)
_STILL_LEVELS = 10
_STILL_SHARE = 0.5
# A candidate re-locked on by its PSR alone (`recover`) must still show some of the target's colours: singer1
# came out at 0.14-0.38 of her usual colour score; an empty rendered background scores 0.02-0.03 at a PSR of 0.73
_RECOVER_COLOUR = 0.1
_FINE_X = np.ascontiguousarray(np.broadcast_to(_FINE[None, :], (_FINE.size, _FINE.size)), dtype=np.float32)
_FINE_Y = np.ascontiguousarray(_FINE_X.T)


@dataclass(frozen=True)
class ModelStep:
    """What the model says about one frame."""

    box: Rect  # clipped to the image
    centre: tuple[float, float]
    confidence: float  # 0..1
    psr: float
    colour: float  # colour factor 0..1
    lost: bool
    # the PSR and the colour score over their usual levels (uncapped: 1 = as usual), and the merged
    # response's peak: what the confidence is made of, kept for calibrating it offline (bench_vision)
    psr_ratio: float = 1.0
    colour_ratio: float = 1.0
    peak: float = 1.0


class TargetModel:
    """One target's Staple-style tracker. Full-frame pixel coordinates; BGR uint8 frames."""

    def __init__(self, cfg: ModelConfig, image: np.ndarray, box: Rect) -> None:
        if image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(f"target model: expected a BGR image (h, w, 3), got {image.shape}")
        H, W = image.shape[:2]
        box = box.clip(W, H)
        self._psr_avg = cfg.psr_full
        self._colour_avg = 1.0
        if box.empty:
            raise ValueError("target model: the box lies outside the image")
        self.cfg = cfg
        self.frame_size = (W, H)
        self.centre = box.centre
        self.base = (float(box.w), float(box.h))
        self.scale = 1.0
        avg = (box.w + box.h) / 2.0
        win = (box.w + 2 * cfg.padding * avg, box.h + 2 * cfg.padding * avg)
        self.k = cfg.template / math.sqrt(win[0] * win[1])  # template px per image px at scale 1
        c = cfg.cell
        self.cells = (_fft_size(win[0] * self.k / c), _fft_size(win[1] * self.k / c))
        self.tsize = (self.cells[0] * c, self.cells[1] * c)  # template w, h (px)
        wc, hc = self.cells
        hy, hx = np.hanning(hc + 2)[1:-1], np.hanning(wc + 2)[1:-1]  # the cosine window
        sig = math.sqrt(box.w * box.h) * self.k / c * cfg.sigma
        iy = np.arange(hc) - hc // 2
        ix = np.arange(wc) - wc // 2
        y = np.exp(-0.5 * (iy[:, None] ** 2 + ix[None, :] ** 2) / (sig * sig))
        # The 2-D DFTs are matrix products with DFT matrices kept for good: on a grid of 16 x 16 cells
        # that is cheaper than an FFT call, the cosine window folds into the forward matrices (it is
        # separable) and the inverse's rows are rolled so its output comes centred (index hc//2, wc//2 =
        # no shift). Complex64 all through, like the features' spectra (no mixed-type temporaries).
        fy_, fx_ = np.fft.fftfreq(hc), np.fft.fftfreq(wc)
        dft_y = np.exp(-2j * np.pi * np.outer(np.arange(hc), np.arange(hc)) / hc)
        dft_x = np.exp(-2j * np.pi * np.outer(np.arange(wc), np.arange(wc)) / wc)
        self._dft_y = (dft_y * hy[None, :]).astype(np.complex64)
        self._dft_xt = np.ascontiguousarray((dft_x * hx[None, :]).T.astype(np.complex64))
        self._idft_y = np.roll(np.conj(dft_y) / hc, hc // 2, axis=0).astype(np.complex64)
        self._idft_xt = np.ascontiguousarray(np.roll(np.conj(dft_x) / wc, wc // 2, axis=0).T.astype(np.complex64))
        self._yf = np.fft.fft2(np.roll(y, (-(hc // 2), -(wc // 2)), axis=(0, 1))).astype(np.complex64)
        tw, th = self.tsize
        gx = (tw - 1) / 2.0 + c * (np.arange(wc) - wc // 2)
        gy = (th - 1) / 2.0 + c * (np.arange(hc) - hc // 2)
        self._col_x = np.ascontiguousarray(np.broadcast_to(gx[None, :], (hc, wc)), dtype=np.float32)
        self._col_y = np.ascontiguousarray(np.broadcast_to(gy[:, None], (hc, wc)), dtype=np.float32)
        self._fy = fy_[:, None].astype(np.float32)
        self._fx = fx_[None, :].astype(np.float32)
        # the centred response's spectrum is the uncentred one's with odd frequencies' signs flipped
        self._half_shift = ((-1.0) ** (np.arange(hc)[:, None] + np.arange(wc)[None, :])).astype(np.float32)
        # Fourier-series phases at (every cell peak + the fine offsets), by peak row / column: a table
        # instead of complex exponentials every frame
        self._fine_y = np.exp(2j * np.pi * (np.arange(hc)[:, None, None] + _FINE[None, :, None]) * fy_[None, None, :]
                              ).astype(np.complex64)
        self._fine_x = np.exp(2j * np.pi * (np.arange(wc)[:, None, None] + _FINE[None, :, None]) * fx_[None, None, :]
                              ).astype(np.complex64)
        self._num: np.ndarray | None = None
        self._den: np.ndarray | None = None
        self._fine_cf: tuple[np.ndarray, tuple[int, int], np.ndarray] | None = None  # see _refine
        self.colour = ColourModel(cfg.colour_rate, cfg.distractor_weight)
        self.scaler = ScaleFilter(self.base, cfg.scales, cfg.scale_step, rate=cfg.scale_rate) if cfg.scales > 1 else None
        self._masks()
        self.lost = False
        self.lost_frames = 0
        self._frames = 0
        self._unlearnt = 0  # confident frames since the filters last learnt
        self._candidates: Iterator[tuple[float, float]] | None = None
        self._prev_psr: float | None = None  # the last tracked frame's PSR (None: none since the last loss)
        self._prev_colour: float | None = None  # and its colour score
        self._fell_on: np.ndarray | None = None  # the frame of a loss on a one-frame fall (see _after_fall)
        self._seen = self.centre  # where the target was last seen (confident), the centre of re-detection's reach
        self._tentative: tuple[float, float] | None = None
        self._distractors: list[tuple[int, int]] = []
        self.last = ModelStep(self.box, self.centre, 1.0, math.inf, 1.0, False)
        self._extent_of = ColourExtent((self.base[0] * self.k, self.base[1] * self.k))  # in template px
        self._extent_ref: float | None = None  # the colour extent's first measurement (the first learning frame's)
        self._extent = 0.0  # log of the colour extent over that, followed over the confident frames
        self._learn(image, rate=1.0)
        # the first tracked frame's scores set the levels the confidence is measured against (the
        # learning frame's own would be a perfect match)
        self._levels_set = False

    def shift(self, dx: float, dy: float) -> None:
        """The camera turned: the target moved by (dx, dy) px in the image."""
        self.centre = self._clamp((self.centre[0] + dx, self.centre[1] + dy))

    def rescale_to(self, w: float, h: float) -> None:
        """Another measurement of the target's size (px): the scale moves to it (the aspect stays)."""
        bw, bh = self.base
        want = math.sqrt(max(1.0, w) * max(1.0, h) / (bw * bh))
        step = self.cfg.scale_step  # at most one scale step a frame: a blob that grows fast is not believed
        self.scale = min(max(want, self.scale / step, 0.2), self.scale * step, 5.0)

    # -- geometry ------------------------------------------------------------------------
    @property
    def size(self) -> tuple[float, float]:
        return self.base[0] * self.scale, self.base[1] * self.scale

    @property
    def box(self) -> Rect:
        return self._rect(*self.size)

    @property
    def reported_box(self) -> Rect:
        """The box a step reports: the model's, its size moved `extent_weight` of the way (in log) to the
        colour extent's measurement (see `_note_extent`)."""
        g = math.exp(self.cfg.extent_weight * self._extent)
        w, h = self.size
        return self._rect(w * g, h * g)

    def _rect(self, w: float, h: float) -> Rect:
        cx, cy = self.centre
        r = Rect(int(round(cx - (w - 1) / 2.0)), int(round(cy - (h - 1) / 2.0)), max(1, int(round(w))),
                 max(1, int(round(h))))
        W, H = self.frame_size
        clipped = r.clip(W, H)
        return clipped if not clipped.empty else Rect(min(max(0, r.x), W - 1), min(max(0, r.y), H - 1), 1, 1)

    def _masks(self) -> None:
        """Template-pixel masks: the object core (box shrunk by inner padding) and the ring outside the box."""
        tw, th = self.tsize
        bw, bh = self.base[0] * self.k, self.base[1] * self.k
        avg = (bw + bh) / 2.0
        fw, fh = max(2.0, bw - self.cfg.inner_padding * avg), max(2.0, bh - self.cfg.inner_padding * avg)
        cx, cy = (tw - 1) / 2.0, (th - 1) / 2.0
        ys, xs = np.mgrid[0:th, 0:tw]
        self._fg = (np.abs(xs - cx) <= fw / 2.0) & (np.abs(ys - cy) <= fh / 2.0)
        self._bg = ~((np.abs(xs - cx) <= bw / 2.0) & (np.abs(ys - cy) <= bh / 2.0))
        self._obj = (max(1, int(round(bw))), max(1, int(round(bh))))
        self._mask_cache: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}

    def _window(self, image: np.ndarray, centre: tuple[float, float]) -> np.ndarray:
        tw, th = self.tsize
        s = self.scale / self.k
        return crop_resize(image, centre[0], centre[1], tw * s, th * s, tw, th)

    # -- the two learners ----------------------------------------------------------------
    def _cells(self, patch: np.ndarray) -> np.ndarray:
        return hog_cells(grey(patch), self.cfg.cell)[0]

    def _dft(self, cells: np.ndarray) -> np.ndarray:
        """Cosine-windowed 2-D DFT of (C, hc, wc) feature cells, (C, hc, wc) complex64."""
        return (self._dft_y @ cells) @ self._dft_xt

    def _learn(self, image: np.ndarray, rate: float | None = None, patch: np.ndarray | None = None,
               cells: np.ndarray | None = None, xf: np.ndarray | None = None, shift: tuple[float, float] = (0.0, 0.0),
               scale_shift: int | None = None, frames: int = 1, cf_shift: tuple[float, float] | None = None) -> None:
        """Blend in the target at the current centre. Given the search window's `patch` and its `cells`
        and the target's offset in it (`shift`, cells), they are re-centred instead of cut again.
        `frames`: the confident frames this update stands for (the learning rates are compounded).

        `cf_shift` (cells; default `shift`): where the correlation filter learns the target, its own
        peak. Why not at the merged position, as Staple does: the colour response is a box average of
        the colour likelihood, flat wherever the box covers the target's colours, so any neighbour of
        the same colour (a face's neck, a singer's arm) tilts it, and the merged peak sits a fraction of
        a cell off the filter's (0.12 cells at the median on the development sequences). A filter taught
        there learns that offset as the target's appearance and peaks there in the next frame, where the
        colour pulls again: the box walks off the target (girl: 4-14 px below the face's centre, 16 wrong
        frames). Taught at its own peak, the filter keeps the target's own centre; the colour still moves
        the reported box and decides when the two disagree by more than `_OWN_PEAK_CELLS`. The colour
        histograms learn at the merged position as before."""
        first = self._num is None or self._den is None or rate == 1.0
        if patch is None or cells is None:
            patch = self._window(image, self.centre)
            cells = self._cells(patch)
            shift, xf = (0.0, 0.0), None
        # Re-centred on the target: by whole cells in space (the window stays put), then by the fraction
        # left in the Fourier domain (window and all, by under half a cell)
        msx, msy = int(round(shift[0])), int(round(shift[1]))  # the colour masks': the merged position
        dx, dy = shift if cf_shift is None else cf_shift
        sx, sy = int(round(dx)), int(round(dy))
        if sx or sy:
            cells = np.roll(cells, (-sy, -sx), axis=(1, 2))
            xf = None
        if xf is None:
            xf = self._dft(cells)
        if dx != sx or dy != sy:
            # the phase ramp is separable: a column and a row of phases
            xf = xf * (np.exp(np.complex64(2j * np.pi) * self._fy * np.float32(dy - sy))
                       * np.exp(np.complex64(2j * np.pi) * self._fx * np.float32(dx - sx)))
        num = np.conj(xf)
        num *= self._yf
        den = (xf.real * xf.real + xf.imag * xf.imag).sum(axis=0)
        if first:
            self._num, self._den = num, den
        else:  # blended in place (no temporaries the size of the spectra beyond the new ones)
            r = np.float32(1.0 - (1.0 - self.cfg.cf_rate) ** frames if rate is None else rate)
            assert self._num is not None and self._den is not None
            self._num *= 1 - r
            num *= r
            self._num += num
            self._den *= 1 - r
            den *= r
            self._den += den
        fg, bg = self._shifted_masks(msx, msy)
        dis = self._distractor_mask() & bg if self._distractors else None
        self.colour.learn(patch, fg, bg, dis, rate=1.0 if first else 1.0 - (1.0 - self.colour.learning_rate) ** frames)
        if self.scaler is not None:
            if first:
                self.scaler.learn(image, self.centre, self.size, rate=1.0)
            elif scale_shift is not None:
                self.scaler.learn(None, self.centre, self.size, shift=scale_shift)

    def _shifted_masks(self, sx: int, sy: int) -> tuple[np.ndarray, np.ndarray]:
        """The object and ring masks moved by whole cells (kept: a target moves by a few cells at most)."""
        key = (sx, sy)
        got = self._mask_cache.get(key)
        if got is None:
            c = self.cfg.cell
            got = (np.roll(self._fg, (sy * c, sx * c), axis=(0, 1)), np.roll(self._bg, (sy * c, sx * c), axis=(0, 1)))
            if len(self._mask_cache) > 64:
                self._mask_cache.clear()
            self._mask_cache[key] = got
        return got

    def _distractor_mask(self) -> np.ndarray:
        tw, th = self.tsize
        m = np.zeros((th, tw), bool)
        ow, oh = self._obj
        for x, y in self._distractors:
            m[max(0, y - oh // 2):y + oh // 2 + 1, max(0, x - ow // 2):x + ow // 2 + 1] = True
        return m

    def _responses(self, patch: np.ndarray, zf: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """CF and colour response maps on the cell grid, centred (index hc//2, wc//2 = no shift), and the PSR."""
        assert self._num is not None and self._den is not None
        spec = (self._num * zf).sum(axis=0) / (self._den + self.cfg.lam)
        cf = ((self._idft_y @ spec) @ self._idft_xt).real
        self._spec = spec
        lik = self.colour.likelihood(patch)
        ow, oh = self._obj
        box = cv2.boxFilter(lik, -1, (min(ow, lik.shape[1]), min(oh, lik.shape[0])), normalize=True,
                            borderType=cv2.BORDER_CONSTANT)
        # sampled (bilinear) exactly where each cell of the CF response puts the target's centre
        col = cv2.remap(box, self._col_x, self._col_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        self._lik = lik
        return cf, col, _psr(cf)

    def _object_box_at(self, dx: float, dy: float) -> tuple[tuple[int, int, int, int], tuple[float, float]]:
        """The object's box (x0, y0, x1, y1 px in the window, clipped) centred at offset (dx, dy) cells, and
        that centre (px)."""
        tw, th = self.tsize
        c = self.cfg.cell
        ow, oh = self._obj
        cx, cy = (tw - 1) / 2.0 + dx * c, (th - 1) / 2.0 + dy * c
        x0, y0 = int(round(cx - (ow - 1) / 2.0)), int(round(cy - (oh - 1) / 2.0))
        return (max(0, x0), max(0, y0), min(tw, x0 + ow), min(th, y0 + oh)), (cx, cy)

    def _colour_centre(self, dx: float, dy: float) -> tuple[float, float]:
        """One mean-shift step on the object likelihood inside the box at offset (dx, dy) cells: the
        offset (cells) of the box's colour mass centre. A correlation filter lags a target moving over a
        still background (the background in its window matches where it was); the colour mass does not."""
        lik = self._lik
        (xa, ya, xb, yb), (cx, cy) = self._object_box_at(dx, dy)
        ow, oh = self._obj
        c = self.cfg.cell
        if xb - xa < 2 or yb - ya < 2:
            return 0.0, 0.0
        w = lik[ya:yb, xa:xb] - 0.5
        np.maximum(w, 0.0, out=w)
        total = float(w.sum())
        if total < 0.05 * ow * oh:
            return 0.0, 0.0
        mx = float((w.sum(axis=0) * np.arange(xa, xb)).sum()) / total - cx
        my = float((w.sum(axis=1) * np.arange(ya, yb)).sum()) / total - cy
        return mx / c, my / c

    def _evaluate(self, image: np.ndarray, centre: tuple[float, float]) -> "_Found":
        """Locate the target in the window at `centre`."""
        patch = self._window(image, centre)
        cells = self._cells(patch)
        zf = self._dft(cells)
        cf, col, psr = self._responses(patch, zf)
        m = self.cfg.merge
        merged = (1.0 - m) * cf + m * col
        py, px = np.unravel_index(int(np.argmax(merged)), merged.shape)
        wc, hc = self.cells
        fy, fx = self._refine(cf, col, py, px, m)
        dx = px - wc // 2 + fx
        dy = py - hc // 2 + fy
        # the filter's own peak (where it learns, see _learn), unless it is far from the merged one
        cy, cx = np.unravel_index(int(np.argmax(cf)), cf.shape)
        gy, gx = self._refine(cf, col, cy, cx, 0.0)
        own = (cx - wc // 2 + gx, cy - hc // 2 + gy)
        if math.hypot(own[0] - dx, own[1] - dy) > _OWN_PEAK_CELLS:
            own = (dx, dy)
        if self.cfg.colour_centre > 0:
            mx, my = self._colour_centre(dx, dy)
            dx += self.cfg.colour_centre * mx
            dy += self.cfg.colour_centre * my
        step = self.cfg.cell * self.scale / self.k
        new = (centre[0] + dx * step, centre[1] + dy * step)
        colour = self._seen_colour(patch, dx, dy)
        conf = self._confidence(psr, colour)
        return _Found(new, conf, psr, colour, patch, cells, zf, (dx, dy), col, float(merged[py, px]), own)

    def _seen_colour(self, patch: np.ndarray, dx: float, dy: float) -> float:
        """The confidence's colour score: the mean object likelihood over the box at offset (dx, dy) cells,
        a colour the object has never shown counting 0.

        Not the merged response's colour value: there a colour seen in
        neither histogram is even odds (0.5), which on a cluttered target is
        above its own usual score, so an occluder of new colours in front of
        it scored as well as the target did (real sequences with a pasted
        occluder: 14 of 53 hidden frames below `lost`; with this score 37).
        """
        (xa, ya, xb, yb), _ = self._object_box_at(dx, dy)
        if xb <= xa or yb <= ya:
            return 0.0
        lik = self.colour.seen_likelihood(patch, (xa, ya, xb, yb))
        ow, oh = self._obj
        return float(lik.sum(dtype=np.float64)) / (ow * oh)  # outside the window counts 0, as in the box filter

    def _refine(self, cf: np.ndarray, col: np.ndarray, py: int, px: int, m: float) -> tuple[float, float]:
        """Sub-cell peak: the CF response interpolated by its Fourier series (exact for a band-limited
        map) and the colour response bilinearly, merged with colour weight `m` (0: the CF alone), on a
        grid of 1/8 cell round the cell peak."""
        hc, wc = cf.shape
        # the CF's grid is kept: _evaluate asks again round the CF's own peak, most often the merged one
        kept = self._fine_cf
        if kept is not None and kept[0] is self._spec and kept[1] == (py, px):
            fine = kept[2]
        else:
            spec = self._spec * self._half_shift  # the centred response's spectrum
            fine = ((self._fine_y[py] @ spec) @ self._fine_x[px].T).real * (1.0 / (hc * wc))
            self._fine_cf = (self._spec, (py, px), fine)
        if m > 0:
            fine_col = cv2.remap(col, _FINE_X + np.float32(px), _FINE_Y + np.float32(py), cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_REPLICATE)
            fine = (1.0 - m) * fine + m * fine_col
        j, i = np.unravel_index(int(np.argmax(fine)), fine.shape)
        return float(_FINE[j]), float(_FINE[i])

    def _confidence(self, psr: float, colour: float) -> float:
        """0..1: the PSR and the colour score against their own averages over the confident frames.

        Relative, because a HOG filter's PSR on a sharp textured target and on
        a blurred plain one differ threefold while both are right; what says
        "not the target" is a fall from the target's usual level (an occluder
        or a look-alike scores well below it on one or both). The PSR level is
        capped at `psr_full`: a still, noise-free scene scores 100 and more, and
        a target that then moves must not count as lost at a PSR of 15.
        """
        if not math.isfinite(psr):
            return 0.0
        q_psr, q_col = self._ratios(psr, colour)
        return min(1.0, q_psr) * min(1.0, q_col)

    def _ratios(self, psr: float, colour: float) -> tuple[float, float]:
        """The PSR and the colour score over their usual levels (times `psr_fall`), uncapped."""
        if not math.isfinite(psr):
            return 0.0, 0.0
        if not self._levels_set:
            self._psr_avg, self._colour_avg = psr, max(colour, 1e-3)
            self._levels_set = True
        ref = min(self._psr_avg, self.cfg.psr_full)
        return (psr / max(ref * self.cfg.psr_fall, 1e-6),
                colour / max(self._colour_avg * self.cfg.psr_fall, 1e-6))

    def _fall(self, psr: float, colour: float) -> float:
        """The one-frame fall: this frame's PSR over the previous tracked frame's, times its colour score's
        over the previous one's (capped at 1: colours that rise are no evidence either way; floored at
        `_COLOUR_FALL_FLOOR`: light changes colours too); 1 when there is no previous frame. Below `psr_drop` the target counts as hidden (see `step`).

        Why: the usual-level ratios alone cannot tell an occluder from blur.
        A blurred deer's PSR sinks to a fifth of its usual level over a few
        frames while its colours stay hers (right, confidence 0.22); an
        occluder arriving in front of a target changes the window in one
        frame: its PSR falls to 0.27-0.29 of the last frame's (coke, singer1,
        an occluder whose colours match theirs), or its PSR to 0.54 and its
        colour score to 0.44 (tiger1). Right frames of the development
        sequences fall to 0.40 at the lowest (deer, blur). The previous PSR is
        capped at twice `psr_full`, so a still synthetic scene (PSR 100) whose
        target starts to move does not count as a fall.
        """
        prev, prev_colour = self._prev_psr, self._prev_colour
        if prev is None or not math.isfinite(prev) or not math.isfinite(psr):
            return 1.0
        ref = min(prev, 2.0 * self.cfg.psr_full)
        q = psr / ref if ref > 1e-6 else 1.0
        if prev_colour is not None and prev_colour > 1e-6:
            q *= min(1.0, max(_COLOUR_FALL_FLOOR, colour / prev_colour))
        return q

    def _note_confident(self, psr: float, colour: float, weight: float = 1.0) -> None:
        """The usual levels follow a confident frame, weighted by its confidence (0..1).

        Weighted, because a target sliding behind an occluder scores a little
        lower each frame, always above `lost`: levels that followed those
        frames at the full rate sank to the occluder's own scores, so its edge
        went on counting as the target, never lost (the rendered "occlusion"
        sequence: 0 of 13 hidden frames below `lost`; weighted: 13 of 13).
        """
        r = self.cfg.confidence_rate * min(1.0, max(0.0, weight))
        if math.isfinite(psr):
            self._psr_avg = psr if self._psr_avg is None else (1.0 - r) * self._psr_avg + r * psr
        self._colour_avg = colour if self._colour_avg is None else (1.0 - r) * self._colour_avg + r * colour

    # -- the frame -----------------------------------------------------------------------
    def step(self, image: np.ndarray, candidates: Sequence[tuple[float, float]] = ()) -> ModelStep:
        """Track one frame: locate, re-scale, learn when confident; search for the target while lost.

        `candidates` (while lost): centres to verify first, best first (the
        pipeline's colour blobs, nearest the predicted position first).
        """
        H, W = image.shape[:2]
        self.frame_size = (W, H)
        if self.lost:
            return self._search(image, candidates)
        f = self._evaluate(image, self.centre)
        fell = self._fall(f.psr, f.colour) < self.cfg.psr_drop
        if fell:  # hidden in one frame: lost, and re-locked only on the target's own level (see _search)
            f.confidence = min(f.confidence, self.cfg.lost * 0.999)
        self._prev_psr, self._prev_colour = f.psr, f.colour
        ratios = self._ratios(f.psr, f.colour)  # against the levels before this frame counts
        if not fell:  # else the target stays where it was last seen: the fallen peak is the occluder's
            self.centre = self._clamp(f.centre)
        if f.confidence >= self.cfg.lost:
            self._seen = self.centre
            self._note_confident(f.psr, f.colour, f.confidence)
            shift = self._rescale(image)
            self._unlearnt += 1
            # Sparse updates (as ECO, Danelljan et al. CVPR 2017): the filters and histograms learn every
            # `learn_every` confident frames (and with every scale step), at the rate that makes up for the
            # frames between, so their memory stays the same
            if self._unlearnt >= self.cfg.learn_every or shift is not None:
                self._note_distractors(f.colour_map)
                self._note_extent(f.shift, self._unlearnt)
                self._learn(image, patch=f.patch, cells=f.cells, xf=f.zf, shift=f.shift, scale_shift=shift,
                            frames=self._unlearnt, cf_shift=f.cf_shift)
                self._unlearnt = 0
            self.lost_frames = 0
        else:
            self._lose()
            self._fell_on = image.copy() if fell else None
        self.last = ModelStep(self.reported_box, self.centre, f.confidence, f.psr, f.colour, self.lost, *ratios,
                              f.peak)
        return self.last

    def _note_extent(self, shift: tuple[float, float], frames: int = 1) -> None:
        """Follow the colour extent (vision.colour_extent) round the new centre in this frame's window;
        `frames`: the confident frames this measurement stands for (measured on the frames the model
        learns, as sparsely, at the compounded rate).

        Why: the scale filter follows the target's appearance, not its
        outline; when the outline changes without a zoom (a head turning
        away, all hair) the colours still reach where the target does.
        Measured against its first measurement (the first frame the model
        learns: the drawn box need not be where the colours end), smoothed
        at `extent_rate`, and only reported: the model's scale, windows and filters stay the
        scale filter's, so the measurement cannot feed back into tracking.
        """
        if self.cfg.extent_weight <= 0.0:
            return
        tw, th = self.tsize
        c = self.cfg.cell
        centre = ((tw - 1) / 2.0 + shift[0] * c, (th - 1) / 2.0 + shift[1] * c)
        e = self._extent_of.measure(self._lik, centre)
        if not math.isfinite(e):
            return
        if self._extent_ref is None:
            self._extent_ref = e
        r = 1.0 - (1.0 - self.cfg.extent_rate) ** frames
        self._extent = (1.0 - r) * self._extent + r * math.log(e / self._extent_ref)

    def _rescale(self, image: np.ndarray) -> int | None:
        """Apply the scale filter's estimate; the scale steps taken (None: no scale filter)."""
        self._frames += 1
        if self.scaler is None or self._frames % self.cfg.scale_every:
            return None
        f, steps = self.scaler.estimate(image, self.centre, self.size)
        W, H = self.frame_size
        bw, bh = self.base
        lo = max(0.2, 6.0 / min(bw, bh))
        hi = max(lo, min(5.0, W / bw, H / bh))
        new = min(max(self.scale * f, lo), hi)
        if new != self.scale * f:
            steps = 0 if new == self.scale else steps
        self.scale = new
        return steps

    def _note_distractors(self, col: np.ndarray) -> None:
        """Colour-response peaks away from the target that rival it: their colours join the background."""
        self._distractors = []
        if self.cfg.distractor_weight <= 0:
            return
        wc, hc = self.cells
        ow, oh = self._obj
        c = self.cfg.cell
        top = float(col[hc // 2, wc // 2])
        if top <= 0:
            return
        peaks = (col >= cv2.dilate(col, _KERNEL3)) & (col > 0.7 * top)
        ys, xs = np.nonzero(peaks)
        if ys.size == 0:
            return
        tw, th = self.tsize
        px = c * (xs - wc // 2)  # offsets from the window centre, template px
        py = c * (ys - hc // 2)
        far = (np.abs(px) > ow) | (np.abs(py) > oh)
        self._distractors = [(int(round((tw - 1) / 2.0 + x)), int(round((th - 1) / 2.0 + y)))
                             for x, y in zip(px[far].tolist(), py[far].tolist())]

    def _clamp(self, p: tuple[float, float]) -> tuple[float, float]:
        W, H = self.frame_size
        return min(max(p[0], 0.0), W - 1.0), min(max(p[1], 0.0), H - 1.0)

    def declare_lost(self) -> ModelStep:
        """Another cue (a configured colour class finding nothing on the box) says the target is not here."""
        if not self.lost:
            self._lose()
        self.last = dataclasses.replace(self.last, confidence=min(self.last.confidence, self.cfg.lost * 0.999),
                                        lost=True)
        return self.last

    def _lose(self) -> None:
        self.lost = True
        self.lost_frames = 1
        self._prev_psr = self._prev_colour = None
        self._candidates = self._search_centres()
        self._tentative = None

    def _search_centres(self) -> Iterator[tuple[float, float]]:
        """Windows around the last position, ring after ring, then tiles over the whole frame, forever."""
        W, H = self.frame_size
        tw, th = self.tsize
        s = self.scale / self.k
        sw, sh = tw * s * 0.5, th * s * 0.5  # neighbouring windows overlap by half
        cx, cy = self.centre
        for ring in (1, 2):
            for j in range(-ring, ring + 1):
                for i in range(-ring, ring + 1):
                    if max(abs(i), abs(j)) == ring:
                        p = (cx + i * sw, cy + j * sh)
                        if 0 <= p[0] < W and 0 <= p[1] < H:
                            yield p
        while True:
            for y in np.arange(sh / 2.0, H + sh / 2.0, sh):
                for x in np.arange(sw / 2.0, W + sw / 2.0, sw):
                    yield float(min(x, W - 1)), float(min(y, H - 1))

    def _search(self, image: np.ndarray, candidates: Sequence[tuple[float, float]] = ()) -> ModelStep:
        """While lost: the last (or tentative) position, the given candidates, then the search pattern's
        next windows up to `redetect_windows`; the first that passes `relock` (else the best) is verified
        on the next frame before the model re-locks on it."""
        self.lost_frames += 1
        cfg = self.cfg
        starts = [self._tentative or self.centre] + list(candidates)[:_MAX_CANDIDATES]
        assert self._candidates is not None
        starts += [next(self._candidates) for _ in range(max(0, cfg.redetect_windows - len(starts)))]
        best = None
        for c in starts:
            f = self._evaluate(image, c)
            at = self._clamp(f.centre)
            # a candidate mostly beyond the frame edge cannot be verified: its window there is replicated
            # border pixels, on which look-alikes score well (real sequences with a pasted occluder: the
            # false re-locks on deer, singer1 and tiger1 were all boxes 50-72 % inside the frame)
            conf = f.confidence if self._inside(at) >= _RELOCK_INSIDE else min(f.confidence, cfg.relock * 0.999)
            if not self._within_reach(at):
                conf = min(conf, cfg.relock * 0.999)
            if self._fell_on is not None:
                conf = self._after_fall(image, c, f, conf)
            if best is None or conf > best[1]:
                best = (at, conf, f.psr, f.colour, f.peak)
            if conf >= cfg.relock:
                break
        assert best is not None
        new, conf, psr, colour, peak = best
        if conf >= cfg.relock:
            t = self._tentative
            near = t is not None and math.hypot(new[0] - t[0], new[1] - t[1]) <= 0.5 * max(self.size)
            if near:
                self.centre = new
                self.lost = False
                self.lost_frames = 0
                self._tentative = None
                self._prev_psr, self._prev_colour = psr, colour
                self._fell_on = None
                self._seen = new
                self._rescale(image)
                self._learn(image)
                self._unlearnt = 0
                self.last = ModelStep(self.reported_box, self.centre, conf, psr, colour, False,
                                      *self._ratios(psr, colour), peak)
                return self.last
            self._tentative = new
        else:
            self._tentative = None
        self.last = ModelStep(self.reported_box, self.centre, min(conf, cfg.lost * 0.999), psr, colour, True,
                              *self._ratios(psr, colour), peak)
        return self.last


    def _after_fall(self, image: np.ndarray, c: tuple[float, float], f: "_Found", conf: float) -> float:
        """A candidate's confidence while lost on a fall (see `_fall`): its PSR against the usual level
        and whether its window still shows what it showed on the fall frame decide.

        Why: the occluder itself, never learnt, still scores 0.4-0.5 of the
        target's usual PSR and its colours can match the target's (real
        sequences with a pasted occluder: coke 0.45, confidence above
        `relock`), so the model re-locked on it; but a window whose object box
        is the same pixels as on the frame the PSR fell is what hid the target,
        not the target come back, whatever its PSR. A PSR of `recover` of the
        usual level is the target with some of its colours
        (`_RECOVER_COLOUR`): they may have changed while it was hidden
        (singer1's stage lights: 0.14-0.38 of their usual score after 20 hidden
        frames, PSR 0.71)."""
        cfg = self.cfg
        at = self._clamp(f.centre)
        if self._inside(at) < _RELOCK_INSIDE or not self._within_reach(at):
            return conf  # already held below `relock`
        then = self._fell_on
        (xa, ya, xb, yb), _ = self._object_box_at(*f.shift)
        if then is not None and then.shape == image.shape and xb - xa >= 2 and yb - ya >= 2:
            old = self._window(then, c)[ya:yb, xa:xb].astype(np.int16)
            now = f.patch[ya:yb, xa:xb].astype(np.int16)
            if float((np.abs(now - old).max(axis=2) <= _STILL_LEVELS).mean()) >= _STILL_SHARE:
                return min(conf, cfg.relock * 0.999)
        q_psr, q_col = self._ratios(f.psr, f.colour)
        if q_psr >= cfg.recover and q_col >= _RECOVER_COLOUR:
            return max(conf, cfg.relock)
        return conf

    def _within_reach(self, at: tuple[float, float]) -> bool:
        """A re-detected candidate lies where the target can have gone since it was last seen: within
        `reach` of its larger side per lost frame (at least half a side) of that position.

        Why: the whole-frame search finds look-alikes anywhere, and a still one
        passes the two-frame check as well as the target would (real girl
        sequence with a pasted occluder: the dark chair back, 1.8 box sides
        from her hidden face, matched her hair and face at confidence 0.57 on
        her third hidden frame, and the model followed the chair for good).
        The reach grows with every lost frame, so a target that went far is
        still found, only later."""
        w, h = self.size
        reach = max(w, h) * max(0.5, self.cfg.reach * self.lost_frames)
        return math.hypot(at[0] - self._seen[0], at[1] - self._seen[1]) <= reach

    def _inside(self, centre: tuple[float, float]) -> float:
        """Share of the model's box at `centre` (unclipped) that lies inside the frame."""
        w, h = self.size
        W, H = self.frame_size
        iw = max(0.0, min(centre[0] + w / 2.0, float(W)) - max(centre[0] - w / 2.0, 0.0))
        ih = max(0.0, min(centre[1] + h / 2.0, float(H)) - max(centre[1] - h / 2.0, 0.0))
        return iw * ih / max(1e-9, w * h)


def _fft_size(cells: float) -> int:
    """The nearest even cell count of only factors 2, 3 and 5 (fast FFTs), at least 6."""
    best = 6
    for n in range(6, 129, 2):
        m = n
        for p in (2, 3, 5):
            while m % p == 0:
                m //= p
        if m == 1 and abs(n - cells) < abs(best - cells):
            best = n
    return best


@dataclass
class _Found:
    centre: tuple[float, float]
    confidence: float
    psr: float
    colour: float
    patch: np.ndarray
    cells: np.ndarray
    zf: np.ndarray
    shift: tuple[float, float]  # the target's offset from the window centre, cells
    colour_map: np.ndarray
    peak: float = 1.0  # the merged response's peak
    cf_shift: tuple[float, float] | None = None  # the CF's own peak's offset, cells (None: as `shift`)


_PSR_CAP = 100.0  # a response with no sidelobe to speak of (an unchanged synthetic frame) scores this


def _psr(resp: np.ndarray, exclude: int = 2) -> float:
    """Peak-to-sidelobe ratio: peak minus the sidelobe mean, over its std, a (2e+1)^2 peak window excluded."""
    r = np.ascontiguousarray(resp, np.float32)
    _, peak, _, (px, py) = cv2.minMaxLoc(r)
    win = r[max(0, py - exclude):py + exclude + 1, max(0, px - exclude):px + exclude + 1]
    n = r.size - win.size
    if n < 2:
        return _PSR_CAP
    # sums in double from single-precision parts (a few hundred values of order 1: no cancellation to fear)
    mean = (float(r.sum(dtype=np.float64)) - float(win.sum(dtype=np.float64))) / n
    sq = float(np.vdot(r, r)) - float(np.vdot(win, win))
    var = sq / n - mean * mean
    sd = math.sqrt(max(0.0, var))
    return min(_PSR_CAP, (peak - mean) / sd) if sd > 1e-6 else _PSR_CAP


def _subpixel(resp: np.ndarray, py: int, px: int, axis: int) -> float:
    """Parabolic interpolation of the peak along one axis (no wrap: a border peak stays put)."""
    h, w = resp.shape
    if axis == 1:
        if not 0 < px < w - 1:
            return 0.0
        a, b, c = resp[py, px - 1], resp[py, px], resp[py, px + 1]
    else:
        if not 0 < py < h - 1:
            return 0.0
        a, b, c = resp[py - 1, px], resp[py, px], resp[py + 1, px]
    den = a - 2.0 * b + c
    return float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) if abs(den) > 1e-12 else 0.0
