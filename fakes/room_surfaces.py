"""The room box seen from inside: which surface each pixel ray leaves through, and its shading.

Floor (checker or plain), four walls (a faint panel pattern), ceiling and cliffs, as palette ids and
a per-pixel shade factor; each surface's own normal shading is folded into its palette row, and a
photo-like grain (`fakes.textures`, keys `room.floor.grain` and `room.wall_grain`) modulates the shade.
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

from fakes.textures import TEXELS, TILE_M, grain_texture

LIGHT = np.array([0.35, -0.25, 0.90]) / np.linalg.norm([0.35, -0.25, 0.90])  # from above, a little east
CLIFF = (15, 15, 15)
# Background materials (palette rows), then one row per object drawn this frame.
FLOOR_A, FLOOR_B, CEILING, WALL_W, WALL_E, WALL_S, WALL_N, CLIFF_ID, N_BG = range(9)
# wall shading by texture code (see room_surfaces): panel off, panel on, skirting board, floor/ceiling
SHADE_LUT = np.zeros(256, np.float32)  # a 256-entry table, as cv2.LUT wants
SHADE_LUT[:4] = [1.0, np.float32(1.0) - np.float32(0.07), 0.75, 1.0]


_HALF_TO_FULL = np.array([[0.5, 0.0, 0.0], [0.0, 0.5, 0.0]])  # full-image pixel (x, y) reads half-image (x/2, y/2)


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


def room_surfaces(spec, B: dict[str, np.ndarray], o, dx, dy, dz, seed: int = 0):
    """Exit point of each ray from the room box: floor (checker), walls (panelled), ceiling.

    Each surface has a fixed normal, so its shading is folded into its palette row
    (`background_palette`); only the wall panel texture needs a per-pixel factor.

    Written for speed without changing a pixel: `dz` varies by row only, so its part is
    computed per row; selections are integer arithmetic on boolean masks and a lookup
    table instead of `np.where` and masked stores (several times slower in numpy); every
    array is a kept work buffer (`Renderer._buffers`); and every floating-point value is the same
    expression on the same operands as a plain numpy version would compute.
    The returned arrays are work buffers too: the static layer owns them until the next pass.
    """
    room = spec.room
    ox, oy, oz = o
    ix, iy, tx, ty, tz, tmp = B["ix"], B["iy"], B["tx"], B["ty"], B["tz"], B["tmp"]
    dz_row = np.ascontiguousarray(dz[:, :1])  # (H, 1): one value per row
    with np.errstate(divide="ignore", invalid="ignore"):
        np.divide(1.0, dx, out=ix)
        np.divide(1.0, dy, out=iy)
        iz = 1.0 / dz_row
        # tx = max(-ox / dx, (width - ox) / dx), each as a product with the reciprocal
        np.maximum(np.multiply(ix, -ox, out=tx), np.multiply(ix, room.width - ox, out=tmp), out=tx)
        np.maximum(np.multiply(iy, -oy, out=ty), np.multiply(iy, room.depth - oy, out=tmp), out=ty)
        tz[:] = np.maximum(-oz * iz, (room.wall_height - oz) * iz)
    dz2 = B["dz2"]
    dz2[:] = dz_row
    txy, t, hx, hy, hz = B["txy"], B["t"], B["hx"], B["hy"], B["hz"]
    np.minimum(tx, ty, out=txy)
    np.minimum(txy, tz, out=t)
    on_z = np.less_equal(tz, txy, out=B["on_z"])
    on_x = np.less_equal(tx, ty, out=B["on_x"])
    np.add(np.multiply(t, dx, out=hx), ox, out=hx)
    np.add(np.multiply(t, dy, out=hy), oy, out=hy)
    # Rows that show a wall and rows that show the floor or ceiling are two bands of the image
    # (a horizontal surface seen from inside a box is below or above its wall edges in every
    # column); the wall texture is worked out on the first band, the checker on the second.
    flat_rows = on_z.any(axis=1)
    wall_rows = ~on_z.all(axis=1)
    wr = np.flatnonzero(wall_rows)
    fr = np.flatnonzero(flat_rows)
    Wr = slice(int(wr[0]), int(wr[-1]) + 1) if wr.size else slice(0, 0)
    Fr = slice(int(fr[0]), int(fr[-1]) + 1) if fr.size else slice(0, 0)
    i16 = np.int16
    b1, i1, i2, tmp = B["b1"], B["i1"], B["i2"], B["tmp"]
    wall_x, walls, flat = B["wall_x"], B["walls"], B["flat"]
    ids = walls
    if wr.size:  # walls: west/east by the sign of dx, south/north by the sign of dy
        wx, w, b = wall_x[Wr], walls[Wr], b1[Wr]
        np.copyto(wx, np.greater(dx[Wr], 0, out=b))
        wx += WALL_W
        np.copyto(w, np.greater(dy[Wr], 0, out=b))
        w += WALL_S
        wx -= w
        wx *= on_x[Wr]
        w += wx
    if fr.size:  # floor (checker) or ceiling
        inv_tile = 1.0 / room.floor.tile
        f, j1, j2, tm = flat[Fr], i1[Fr], i2[Fr], tmp[Fr]
        # Hit points on the floor lie inside the room (x, y >= 0), so truncation is floor().
        np.copyto(j1, np.multiply(hx[Fr], inv_tile, out=tm), casting="unsafe")
        np.copyto(j2, np.multiply(hy[Fr], inv_tile, out=tm), casting="unsafe")
        j1 += j2
        j1 &= 1
        np.copyto(f, j1, casting="unsafe")
        f += i16(FLOOR_A - CEILING)
        f *= (dz_row[Fr] < 0).astype(i16)  # the ceiling where the row looks up
        f += i16(CEILING)
    # each row: walls only, floor/ceiling only, or both mixed by on_z
    both = slice(max(Wr.start, Fr.start), min(Wr.stop, Fr.stop))
    for rows in (slice(0, Wr.start), slice(Wr.stop, dx.shape[0])):
        ids[rows] = flat[rows]  # no wall in these rows
    if both.start < both.stop:
        f = flat[both]
        f -= walls[both]
        f *= on_z[both]
        walls[both] += f
    for c in spec.cliffs:
        inside = on_z & (dz2 < 0) & (np.abs(hx - c.x) <= c.size[0] / 2) & (np.abs(hy - c.y) <= c.size[1] / 2)
        ids[inside] = CLIFF_ID
    shade = B["shade"]
    if room.wall_texture:
        for rows in (slice(0, Wr.start), slice(Wr.stop, dx.shape[0])):
            shade[rows] = 1.0  # floor and ceiling only
        if wr.size:
            # code per pixel: 0/1 panel off/on, 2 skirting board, 3 floor or ceiling; shade from a table
            k = 1.0 / 0.6
            j1, j2, tm, b = i1[Wr], i2[Wr], tmp[Wr], b1[Wr]
            hz = np.add(np.multiply(t[Wr], dz2[Wr], out=B["hz"][Wr]), oz, out=B["hz"][Wr])
            np.copyto(j1, np.multiply(hy[Wr], k, out=tm), casting="unsafe")  # along y on the x-walls
            np.copyto(j2, np.multiply(hx[Wr], k, out=tm), casting="unsafe")  # along x on the y-walls
            j1 -= j2
            j1 *= on_x[Wr]
            j1 += j2
            np.copyto(j2, np.multiply(hz, 1.0 / 0.4, out=tm), casting="unsafe")
            j1 += j2
            j1 &= 1
            code, c1 = B["code"][Wr], B["c1"][Wr]
            np.copyto(code, j1, casting="unsafe")
            np.multiply(np.less(hz, 0.08, out=b).view(np.int8), np.int8(2), out=c1)
            np.maximum(code, c1, out=code)
            np.multiply(on_z[Wr].view(np.int8), np.int8(3), out=c1)
            np.maximum(code, c1, out=code)
            cv2.LUT(code.view(np.uint8), SHADE_LUT, dst=shade[Wr])
    else:
        shade.fill(1.0)
    if room.floor.grain > 0 or room.wall_grain > 0:
        _grain(room, B, t, on_x, on_z, oz, seed)
    return t, ids, shade


def _grain(room, B: dict[str, np.ndarray], t, on_x, on_z, oz: float, seed: int) -> None:
    """Multiply the shade by the procedural texture (`fakes.textures`) where each ray leaves the room.

    Texture coordinates are the hit point on its surface: (x, y) on the floor and ceiling, (along the
    wall, height) on a wall; one tile of the texture covers `TILE_M` m and repeats without a seam.
    Worked out on every second pixel and row and scaled up: the texture is smooth at that scale
    (its finest detail is damped, `grain_texture`), and it costs a quarter.
    """
    shade = B["shade"]
    h, w = shade.shape
    q = (slice(0, h, 2), slice(0, w, 2))
    # contiguous copies of the sampled pixels first: every later pass then runs on packed arrays (numpy is
    # several times slower on a view with strides in both axes); in-place passes, the same operations
    hx, hy, tt, zq, xq = (np.ascontiguousarray(a[q]) for a in (B["hx"], B["hy"], t, on_z, on_x))
    dz = B["dz2"][0:h:2, :1]  # one value per row (the rays' z part varies by row only)
    k = np.float32(TEXELS / TILE_M)
    hz = tt * dz + np.float32(oz)
    # u: y on the x-walls (west, east), else x; v: y on the floor and ceiling, else height (shifted so
    # walls and floor do not share a patch)
    wall_along_y = xq > zq
    mx = np.subtract(hy, hx, out=tt)  # mx = (hx + (hy - hx) * wall_along_y) * k
    mx *= wall_along_y
    mx += hx
    mx *= k
    v_wall = np.add(hz, np.float32(0.37 * TILE_M), out=hz)
    my = np.subtract(hy, v_wall, out=hy)  # my = (v_wall + (hy - v_wall) * zq) * k
    my *= zq
    my += v_wall
    my *= k
    # the tile repeats: coordinates wrapped into it here (cv2's BORDER_WRAP costs ten times the lookup),
    # the texture padded by one wrapped texel so interpolation across the seam reads the other side
    tex = cv2.remap(_padded(seed), _wrap(mx), _wrap(my), cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    floor = (dz < 0) & zq
    strength = np.where(floor, np.float32(room.floor.grain), np.float32(room.wall_grain))
    tex *= strength
    tex += np.float32(1.0)
    factor = np.maximum(tex, np.float32(0.05), out=tex)
    # knots at the sampled (even) pixels: piecewise linear, so no odd/even pattern in the steps
    full = cv2.warpAffine(factor, _HALF_TO_FULL, (w, h), dst=B["tex"], flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                          borderMode=cv2.BORDER_REPLICATE)
    cv2.multiply(shade, full, dst=shade)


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

