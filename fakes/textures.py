"""Procedural, photo-like surface texture for the room: generated once per seed and cached.

Why: flat paint and flat tiles give an image whose background has no
texture at all, which no real room has; a tracker tuned on it meets real
clutter for the first time on the robot. Real surfaces (plaster, wood,
carpet, scuffed tiles) have brightness variation at every scale, with
amplitude falling with spatial frequency, roughly as 1/f (the "pink"
spectrum of natural images, Field 1987, "Relations between the statistics
of natural images and the response properties of cortical cells"). Here
that is white noise shaped in the Fourier domain, so the texture is also
periodic (it tiles without seams: each room face's texture samples it at
wrapped coordinates, `fakes.room_planes`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

TEXELS = 256  # per side of the tile
TILE_M = 2.0  # m of floor or wall one tile covers (8 mm per texel)


@lru_cache(maxsize=8)
def grain_texture(seed: int, size: int = TEXELS, beta: float = 2.2) -> np.ndarray:
    """A `size` x `size` float32 tile, zero mean and unit standard deviation, amplitude ~ 1 / f^(beta/2)...

    (power ~ 1/f^beta), from `seed` alone. Read-only: the one cached array is shared by every renderer.
    """
    rng = np.random.default_rng([int(seed), 7])
    white = rng.standard_normal((size, size))
    f = np.fft.fftfreq(size)
    r = np.sqrt(f[:, None] ** 2 + f[None, :] ** 2)
    r[0, 0] = 1.0
    amp = r ** (-beta / 2.0)
    amp[0, 0] = 0.0  # no mean
    amp[r > 0.35] *= 0.3  # texel-scale speckle would only alias at the camera's pixel size
    tex = np.real(np.fft.ifft2(np.fft.fft2(white) * amp))
    tex = (tex - tex.mean()) / tex.std()
    out = np.clip(tex, -3.0, 3.0).astype(np.float32)
    out.flags.writeable = False
    return out
