"""The scene's things as ray-cast primitives: targets (moving, drawn every frame) and the static set.

Each item is (shape function name in `fakes.shapes`, its parameters, RGB colour, target index or -1,
bounding centre, bounding radius), the form `Renderer` draws.
"""

from __future__ import annotations

import math

import numpy as np

from fakes.world import _box_lohi, _panel_ends

SKIN = (225, 185, 150)
TROUSERS = (45, 45, 65)


def target_objects(scene) -> list[tuple]:
    """(shape function, params, RGB colour, target index or -1, bounding centre, bounding radius)."""
    cam = scene.camera
    out = []
    for i, tg in enumerate(scene.targets):
        if not tg.visible:
            continue
        r = tg.size / 2.0
        if tg.shape == "ball":
            c = (tg.x, tg.y, tg.z)
            out.append(("sphere", (c, r), tg.colour, i, c, r))
        elif tg.shape == "disc":
            c = (tg.x, tg.y, tg.z)
            if tg.spec.yaw is None:
                v = np.array([cam.x - c[0], cam.y - c[1], cam.z - c[2]])
                n = tuple(v / max(np.linalg.norm(v), 1e-9))
            else:
                n = (math.cos(tg.spec.yaw), math.sin(tg.spec.yaw), 0.0)
            out.append(("disc", (c, n, r), tg.colour, i, c, r))
        else:
            s = tg.spec.stature
            parts = [(0.0, 0.47 * s, 0.66 * r, TROUSERS, -1), (0.47 * s, 0.82 * s, r, tg.colour, i),
                     (0.82 * s, 0.90 * s, 0.03 * s, SKIN, -1)]
            for z0, z1, rr, col, idx in parts:
                zc, half = (z0 + z1) / 2, (z1 - z0) / 2
                out.append(("cylinder", (tg.x, tg.y, rr, z0, z1), col, idx, (tg.x, tg.y, zc),
                            math.hypot(rr, half)))
            hr = 0.065 * s
            hc = (tg.x, tg.y, s - hr)
            out.append(("sphere", (hc, hr), SKIN, -1, hc, hr))
    return out



def static_objects(scene, spec) -> list[tuple]:
    """Obstacles, occluders and distractors present in the scene, in the same tuple form as `_target_objects`."""
    out = []
    for ob in scene.obstacles:
        if ob.shape == "box":
            lo, hi = _box_lohi(ob)
            c = tuple((lo[k] + hi[k]) / 2 for k in range(3))
            out.append(("box", (lo, hi), ob.colour, -1, c, 0.5 * math.dist(lo, hi)))
        else:
            c = (ob.x, ob.y, ob.height / 2)
            out.append(("cylinder", (ob.x, ob.y, ob.radius, 0.0, ob.height), ob.colour, -1, c,
                        math.hypot(ob.radius, ob.height / 2)))
    for oc in scene.occluders:
        p0, p1 = _panel_ends(oc)
        c = (oc.x, oc.y, (oc.bottom + oc.height) / 2)
        out.append(("panel", (p0, p1, oc.bottom, oc.height), oc.colour, -1, c,
                    0.5 * math.hypot(oc.width, oc.height - oc.bottom)))
    room = spec.room
    for ds in spec.distractors:
        s = ds.size
        if ds.shape == "patch":
            z = 1.0 if ds.z is None else ds.z
            gaps = {"w": ds.x, "e": room.width - ds.x, "s": ds.y, "n": room.depth - ds.y}
            side = min(gaps, key=gaps.get)
            inset = 0.01
            if side in ("w", "e"):
                xw = inset if side == "w" else room.width - inset
                p0, p1 = (xw, ds.y - s / 2), (xw, ds.y + s / 2)
                c = (xw, ds.y, z)
            else:
                yw = inset if side == "s" else room.depth - inset
                p0, p1 = (ds.x - s / 2, yw), (ds.x + s / 2, yw)
                c = (ds.x, yw, z)
            out.append(("panel", (p0, p1, z - s / 2, z + s / 2), ds.colour, -1, c, s * 0.75))
        elif ds.shape == "ball":
            c = (ds.x, ds.y, s / 2 if ds.z is None else ds.z)
            out.append(("sphere", (c, s / 2), ds.colour, -1, c, s / 2))
        else:
            zc = s / 2 if ds.z is None else ds.z
            lo, hi = (ds.x - s / 2, ds.y - s / 2, zc - s / 2), (ds.x + s / 2, ds.y + s / 2, zc + s / 2)
            out.append(("box", (lo, hi), ds.colour, -1, (ds.x, ds.y, zc), s * 0.87))
    return out

