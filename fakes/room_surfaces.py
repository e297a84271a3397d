"""The room box's materials: its surfaces' palette rows (each pre-shaded by its normal), the wall panels'
shading and the light, which `fakes.room_planes` bakes into each face's texture (with the photo-like grain
of `fakes.textures`, keys `room.floor.grain` and `room.wall_grain`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from fakes.textures import TEXELS, grain_texture

LIGHT = np.array([0.35, -0.25, 0.90]) / np.linalg.norm([0.35, -0.25, 0.90])  # from above, a little east
CLIFF = (15, 15, 15)
# Background materials (palette rows), then one row per object drawn this frame.
FLOOR_A, FLOOR_B, CEILING, WALL_W, WALL_E, WALL_S, WALL_N, CLIFF_ID, N_BG = range(9)
# wall shading by texture code (`room_planes`): panel off, panel on, skirting board, floor/ceiling
SHADE_LUT = np.zeros(256, np.float32)  # indexed by the code
SHADE_LUT[:4] = [1.0, np.float32(1.0) - np.float32(0.07), 0.75, 1.0]


@lru_cache(maxsize=8)
def _padded(seed: int) -> np.ndarray:
    return np.pad(grain_texture(seed), ((0, 1), (0, 1)), mode="wrap")


def _wrap(c: np.ndarray) -> np.ndarray:
    """c mod TEXELS, in place (c >= 0: inside the room)."""
    f = np.floor(c * np.float32(1.0 / TEXELS))
    f *= np.float32(TEXELS)
    return np.subtract(c, f, out=c)


def bgr(rgb) -> tuple[float, float, float]:
    return float(rgb[2]), float(rgb[1]), float(rgb[0])


def background_palette(spec) -> list[tuple[float, float, float]]:
    """BGR rows for the room surfaces, each pre-shaded by its (inward) normal."""
    room = spec.room
    amb = spec.lighting.ambient

    def lit(rgb, n):
        k = amb + (1.0 - amb) * (0.5 + 0.5 * float(np.dot(n, LIGHT)))
        return tuple(k * ch for ch in bgr(rgb))

    floor_b = room.floor.colour_b if room.floor.texture == "checker" else room.floor.colour_a
    rows = [None] * N_BG
    rows[FLOOR_A] = lit(room.floor.colour_a, (0, 0, 1))
    rows[FLOOR_B] = lit(floor_b, (0, 0, 1))
    rows[CEILING] = lit(room.ceiling_colour, (0, 0, -1))
    rows[WALL_W] = lit(room.wall_colour, (1, 0, 0))
    rows[WALL_E] = lit(room.wall_colour, (-1, 0, 0))
    rows[WALL_S] = lit(room.wall_colour, (0, 1, 0))
    rows[WALL_N] = lit(room.wall_colour, (0, -1, 0))
    rows[CLIFF_ID] = lit(CLIFF, (0, 0, 1))
    return rows

