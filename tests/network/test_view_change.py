"""A camera notices that its own view changed for good (moved, turned), and nothing else makes it think so."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fakes.building.render import CameraView
from fakes.building.spec import load_building
from fakes.building.world import BuildingWorld
from network.view_change import ViewChange

WORLD = Path(__file__).resolve().parents[2] / "worlds" / "network" / "building.yaml"


def test_a_turned_camera_is_noticed_once_and_robots_people_and_lamps_are_not_a_change():
    spec = load_building(WORLD, ["cameras.4.moved_at=62.0", "cameras.4.move_yaw=1.5708"])  # E turns at 62 s
    w = BuildingWorld(spec)
    views = {c.name: CameraView(spec, c) for c in spec.cameras if c.name in ("C", "E")}
    watch = {n: ViewChange() for n in views}
    changed = {n: [] for n in views}
    share = {n: 0.0 for n in views}
    w.t = 60.0  # robots in C's and E's views, the walker and the blinking pair too
    for _ in range(50):
        w.step(0.1)
        for n, v in views.items():
            if watch[n].step(v.render(w.state())):
                changed[n].append(round(w.t, 1))
            share[n] = max(share[n], watch[n].last_share)
    assert changed == {"C": [], "E": [pytest.approx(62.5, abs=0.15)]}  # the 5th frame of the new view
    assert share["C"] < 0.1 < ViewChange().share < share["E"]  # C's busy view stays far below the threshold


def test_a_brief_flash_is_not_a_change_and_a_lasting_one_is():
    vc = ViewChange(frames=5)
    grey = np.full((48, 64), 120, np.uint8)
    bright = np.full((48, 64), 200, np.uint8)
    assert not vc.step(grey)
    assert [vc.step(bright) for _ in range(4)] == [False] * 4  # 4 frames: a flash
    assert not vc.step(grey)
    assert [vc.step(bright) for _ in range(5)] == [False] * 4 + [True]
    assert not vc.step(bright) and vc.changes == 1  # the new view is the reference now
