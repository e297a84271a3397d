"""What a real camera does to the picture between the lens and the bytes: the simulated camera's model.

The renderer composites the scene's radiance (float32 BGR, 0..255 at unit
exposure); this module turns it into what a webcam delivers, each effect a
world key under `camera:` (docs/readme/camera-model.md) with a realistic
default:

- auto exposure (`camera.auto_exposure`): a control loop steers the total
  exposure E (exposure time x analogue gain) so the image mean reaches
  `target`, as a first-order lag with `time_constant` on log E, metered on
  the frames it draws. The time grows first (up to `max_exposure`), then
  the gain (up to `max_gain`): a dim room gives longer exposures (more
  motion blur) and then more gain (more noise), as on a real sensor.
- auto white balance (`camera.auto_white_balance`): grey world, with its
  own lag, applied with `strength` (real cameras do not neutralise a
  strongly coloured scene completely).
- sensor noise (`camera_noise.sigma` read noise in the darks and
  `camera_noise.shot` shot noise at mid grey, both at unit gain): computed
  in linear light, where the variance is g^2 read^2 + g * shot * signal,
  and carried to output levels through the slope of the camera's transfer
  curve (ITU-R BT.709's OETF: V = 4.5 L below L = 0.018, else
  1.099 L^0.45 - 0.099), so dark areas and high gain are noisier. Drawn
  from a bank of unit normals made once from the world's noise generator.
- motion blur (`camera.motion_blur`): a box blur as long as the image
  motion during the exposure: the camera's own turn (yaw and pitch rate
  times the focal length) for the whole frame, each target's own image
  motion (its velocity and the camera's, projected) over its silhouette.
  The kernel is separable (its horizontal and vertical extents), so a
  diagonal streak is a rectangle of blur rather than a line: cheap, and
  the amount of blur is right.
- defocus (`camera.defocus`): a Gaussian blur, folded into the same
  separable kernel.
- vignetting (`camera.vignetting`): light falls off as 1 - v (r/r_corner)^2,
  folded into the renderer's per-pixel gain (it costs nothing).
- lens distortion (`camera.distortion`): radial k1, k2 in normalised
  coordinates over the camera's own intrinsics (fx, fy, cx, cy at the
  current zoom), as OpenCV's model; applied with precomputed `cv2.remap`
  maps; ground truth is distorted the same way.
- JPEG/MJPEG compression (`camera.jpeg_quality`): `cv2.imencode` and
  decode, as a USB webcam's MJPEG stream.
"""

from __future__ import annotations

import math
from functools import lru_cache

import cv2
import numpy as np

from core.types import Intrinsics
from fakes.world_file import WorldSpec

_LUMA_BGR = (0.114, 0.587, 0.299)  # ITU-R BT.601 luma weights, in OpenCV's channel order
_MIN_EXPOSURE = 1e-4  # s: the shortest exposure a webcam sensor sets
_MID_GREY = 128.0


def oetf(lin: np.ndarray) -> np.ndarray:
    """ITU-R BT.709 opto-electronic transfer: linear light 0..1 -> signal 0..1."""
    lin = np.clip(lin, 0.0, 1.0)
    return np.where(lin < 0.018, 4.5 * lin, 1.099 * np.power(lin, 0.45) - 0.099)


def inverse_oetf(v: np.ndarray) -> np.ndarray:
    """Signal 0..1 -> linear light 0..1 (the inverse of `oetf`)."""
    v = np.clip(v, 0.0, 1.0)
    return np.where(v < 0.081, v / 4.5, np.power((v + 0.099) / 1.099, 1.0 / 0.45))


def oetf_slope(lin: np.ndarray) -> np.ndarray:
    """d signal / d linear light (per unit of both)."""
    lin = np.clip(lin, 1e-6, 1.0)
    return np.where(lin < 0.018, 4.5, 1.099 * 0.45 * np.power(lin, -0.55))


def noise_sigma_table(read: float, shot: float, gain: float) -> np.ndarray:
    """Per output level 0..255, the noise standard deviation (grey levels) at analogue `gain`.

    `read` is the read noise seen in the darks and `shot` the shot noise seen at mid grey, both at unit
    gain; the variances add in linear light.
    """
    d = np.arange(256, dtype=np.float64)
    lin = inverse_oetf(d / 255.0)
    slope = 255.0 * oetf_slope(lin)
    read_lin = read / (255.0 * 4.5)  # the slope in the darks
    lin_mid = float(inverse_oetf(np.array(_MID_GREY / 255.0)))
    shot_k = (shot / (255.0 * float(oetf_slope(np.array(lin_mid))))) ** 2 / lin_mid  # variance per unit signal
    var = (gain * read_lin) ** 2 + gain * shot_k * lin
    return (slope * np.sqrt(var)).astype(np.float32)


def line_kernel(length: float, sigma: float) -> np.ndarray:
    """A 1-D blur kernel: a box `length` px long (ends anti-aliased) convolved with a Gaussian of `sigma` px.

    Cached (read-only result): a still camera asks for the same defocus-only kernel every frame, and
    building one in numpy cost more than the filtering.
    """
    return _line_kernel(max(float(length), 1.0), float(sigma))


@lru_cache(maxsize=256)
def _line_kernel(length: float, sigma: float) -> np.ndarray:
    half = int(math.ceil(length / 2.0 + 3.0 * sigma))
    x = np.arange(-half, half + 1, dtype=np.float64)
    k = np.clip(length / 2.0 + 0.5 - np.abs(x), 0.0, 1.0)
    if sigma > 0:
        g = np.exp(-0.5 * (x / sigma) ** 2)
        k = np.convolve(k, g / g.sum(), mode="same")
    k /= k.sum()
    nz = np.flatnonzero(k > 1e-4)
    r = int(max(half - nz[0], nz[-1] - half))  # trim negligible tails, keep it centred
    out = k[half - r:half + r + 1].astype(np.float32).reshape(-1, 1)
    out.flags.writeable = False
    return out


class Lens:
    """Radial distortion over one camera's intrinsics: remap tables for the picture, and the forward map for truth."""

    def __init__(self, k1: float, k2: float) -> None:
        self.k1, self.k2 = float(k1), float(k2)
        self._maps: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}

    @property
    def active(self) -> bool:
        return self.k1 != 0.0 or self.k2 != 0.0

    def distort(self, u: np.ndarray, v: np.ndarray, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        """Where an ideal (pinhole) pixel position lands in the distorted image."""
        x = (np.asarray(u, np.float64) - intr.cx) / intr.fx
        y = (np.asarray(v, np.float64) - intr.cy) / intr.fy
        r2 = x * x + y * y
        f = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        return intr.cx + intr.fx * x * f, intr.cy + intr.fy * y * f

    def monotone(self, intr: Intrinsics) -> bool:
        """Whether the lens keeps the order of the pixels: along every row of ideal pixel centres the distorted
        u grows, down every column the distorted v grows. Then the extremes of a set of pixels' distorted
        positions are at its rows' and columns' end pixels (`frame_truth`). Worked out once per intrinsics."""
        key = ("monotone", intr.width, intr.height, round(intr.fx, 6), round(intr.fy, 6), intr.cx, intr.cy)
        m = self._maps.get(key)
        if m is None:
            u, v = self.distort(np.arange(intr.width, dtype=np.float64)[None, :],
                                np.arange(intr.height, dtype=np.float64)[:, None], intr)
            m = bool(np.all(np.diff(u, axis=1) > 0) and np.all(np.diff(v, axis=0) > 0))
            if len(self._maps) > 32:
                self._maps.clear()
            self._maps[key] = m
        return m

    def maps(self, intr: Intrinsics) -> tuple[np.ndarray, np.ndarray]:
        """cv2.remap tables (fixed point): for each distorted output pixel, the ideal pixel it shows."""
        key = (intr.width, intr.height, round(intr.fx, 6), round(intr.fy, 6), intr.cx, intr.cy)
        m = self._maps.get(key)
        if m is None:
            xd = ((np.arange(intr.width) - intr.cx) / intr.fx)[None, :].repeat(intr.height, 0)
            yd = ((np.arange(intr.height) - intr.cy) / intr.fy)[:, None].repeat(intr.width, 1)
            x, y = xd.copy(), yd.copy()
            for _ in range(20):  # fixed-point inversion of x_d = x f(r^2); converges fast for mild lenses
                r2 = x * x + y * y
                f = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
                x, y = xd / f, yd / f
            mx = (intr.cx + intr.fx * x).astype(np.float32)
            my = (intr.cy + intr.fy * y).astype(np.float32)
            m = cv2.convertMaps(mx, my, cv2.CV_16SC2)
            if len(self._maps) > 32:
                self._maps.clear()
            self._maps[key] = m
        return m


class CameraModel:
    """One simulated camera's processing: its control loops' state, its lens, its noise bank.

    State (exposure, white balance) advances on the frames drawn, by the scene time between them, so
    a run is deterministic; a frame's exposure is the one the loop had set before it (the lag).
    """

    def __init__(self, spec: WorldSpec, width: int, height: int, noise_rng: np.random.Generator) -> None:
        self.spec = spec.camera
        self.noise_spec = spec.camera_noise
        self.width, self.height = int(width), int(height)
        c = self.spec
        self.exposure = 1.0  # total exposure E: time / unit_exposure x gain
        self.white_balance = np.ones(3)  # BGR gains
        self._last_time: float | None = None
        tint = spec.lighting.colour
        self.tint = np.array([tint[2], tint[1], tint[0]], np.float64)
        self.lens = Lens(c.distortion.k1, c.distortion.k2)
        n = self.width * self.height * 3
        self.noise_extra = max(1024, n // 2)
        noisy = self.noise_spec.sigma > 0 or self.noise_spec.shot > 0
        # A bank of unit normals drawn once; each frame uses a window of it at a seeded offset.
        self.noise_bank = noise_rng.standard_normal(n + self.noise_extra, dtype=np.float32) if noisy else None
        self._sigma_tables: dict[float, np.ndarray] = {}
        self.vignette = self._vignette_map() if c.vignetting > 0 else None

    # ------------------------------------------------------------ exposure
    def exposure_split(self) -> tuple[float, float]:
        """(exposure time s, analogue gain) that give the current total exposure."""
        ae = self.spec.auto_exposure
        want = self.exposure * ae.unit_exposure
        t = min(max(want, _MIN_EXPOSURE), ae.max_exposure)
        return t, max(1.0, want / t)

    def channel_gains(self) -> np.ndarray:
        """BGR multipliers the picture gets from the light's colour, the exposure and the white balance."""
        return self.tint * self.exposure * self.white_balance

    def meter(self, img: np.ndarray, now: float) -> None:
        """Advance the exposure and white-balance loops on a drawn frame (exposed, before noise).

        On three floats in plain Python: numpy's per-call cost on 3-vectors was most of this step.
        """
        dt = 0.0 if self._last_time is None else max(0.0, now - self._last_time)
        self._last_time = now
        means = cv2.mean(img)[:3]
        ae, awb = self.spec.auto_exposure, self.spec.auto_white_balance
        if ae.enabled and dt > 0:
            luma = max(_LUMA_BGR[0] * means[0] + _LUMA_BGR[1] * means[1] + _LUMA_BGR[2] * means[2], 0.5)
            e_max = ae.max_exposure / ae.unit_exposure * ae.max_gain
            e_min = _MIN_EXPOSURE / ae.unit_exposure
            want = min(max(self.exposure * ae.target / luma, e_min), e_max)
            a = 1.0 - math.exp(-dt / ae.time_constant)
            self.exposure = math.exp(math.log(self.exposure) + a * (math.log(want) - math.log(self.exposure)))
        if awb.enabled and dt > 0:
            wb = [float(g) for g in self.white_balance]
            raw = [max(m / g, 0.5) for m, g in zip(means, wb)]  # what the sensor saw before white balance
            grey = math.exp(sum(math.log(r) for r in raw) / 3.0)
            want = [min(max((grey / r) ** awb.strength, 0.5), 2.0) for r in raw]
            want = [v / want[1] for v in want]  # green fixed, as camera ISPs do
            a = 1.0 - math.exp(-dt / awb.time_constant)
            self.white_balance = np.array([math.exp(math.log(g) + a * (math.log(v) - math.log(g)))
                                           for g, v in zip(wb, want)])

    # ------------------------------------------------------------ optics
    def _vignette_map(self) -> np.ndarray:
        cx, cy = (self.width - 1) / 2.0, (self.height - 1) / 2.0
        x = (np.arange(self.width) - cx)[None, :]
        y = (np.arange(self.height) - cy)[:, None]
        r2 = (x * x + y * y) / (cx * cx + cy * cy)
        return (1.0 - self.spec.vignetting * r2).astype(np.float32)

    def blur_kernels(self, du: float, dv: float) -> tuple[np.ndarray, np.ndarray] | None:
        """Separable kernels (horizontal, vertical) for an image motion of (du, dv) px during the exposure."""
        s = self.spec.defocus
        # An image motion that is not a finite number (seen once from the renderer: a random pwm world ended in
        # an IndexError from the empty kernel it made) draws no streak, and a streak longer than the picture
        # smears nothing more than one as long as it.
        cap = float(max(self.width, self.height))
        lx = min(abs(du), cap) if self.spec.motion_blur and math.isfinite(du) else 0.0
        ly = min(abs(dv), cap) if self.spec.motion_blur and math.isfinite(dv) else 0.0
        if s <= 0 and lx < 1.0 and ly < 1.0:
            return None
        return line_kernel(lx, s), line_kernel(ly, s)

    def distort_image(self, img: np.ndarray, intr: Intrinsics, interpolation: int = cv2.INTER_LINEAR) -> np.ndarray:
        m1, m2 = self.lens.maps(intr)
        if interpolation == cv2.INTER_NEAREST:
            return cv2.remap(img, m1, None, cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE)
        return cv2.remap(img, m1, m2, interpolation, borderMode=cv2.BORDER_REFLECT_101)

    # ------------------------------------------------------------ sensor and encoder
    def sigma_table(self) -> np.ndarray:
        _, gain = self.exposure_split()
        g = round(gain, 3)
        t = self._sigma_tables.get(g)
        if t is None:
            t = noise_sigma_table(self.noise_spec.sigma, self.noise_spec.shot, g)
            if len(self._sigma_tables) > 64:
                self._sigma_tables.clear()
            self._sigma_tables[g] = t
        return t

    def quantise(self, img: np.ndarray, noise_offset: int | None, sigma_table: np.ndarray | None) -> np.ndarray:
        """Add the sensor noise for each pixel's level (`sigma_table`, at the frame's gain), round to uint8,
        compress. `img` is float32 (0..255) or already uint8 (the renderer's frame after its exposure)."""
        levels = img if img.dtype == np.uint8 else None
        if noise_offset is not None and self.noise_bank is not None and sigma_table is not None:
            sigma = cv2.LUT(levels if levels is not None else cv2.convertScaleAbs(img), sigma_table)
            n = self.noise_bank[noise_offset:noise_offset + img.size].reshape(img.shape)
            out = cv2.add(img, cv2.multiply(sigma, n, dst=sigma), dtype=cv2.CV_8U)
        else:
            out = levels if levels is not None else cv2.convertScaleAbs(img)  # img >= 0: rounds, saturates
        q = self.spec.jpeg_quality
        if q > 0:
            ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, int(q)])
            out = cv2.imdecode(buf, cv2.IMREAD_COLOR)
        return out
