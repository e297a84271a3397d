"""The simulated building: its world file, its cameras' frames and its faults."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.errors import ConfigError
from fakes.building.render import CameraView
from fakes.building.spec import load_building
from fakes.building.world import BuildingWorld

WORLD = Path(__file__).resolve().parents[2] / "worlds" / "network" / "building.yaml"


def test_world_file_loads_and_a_bad_key_is_named(tmp_path):
    spec = load_building(WORLD)
    assert [c.name for c in spec.cameras] == ["A", "B", "C", "D", "E"] and len(spec.robots) == 2
    bad = tmp_path / "w.yaml"
    bad.write_text(WORLD.read_text().replace("fov: 1.9}", "fov: 9.0}", 1))
    with pytest.raises(ConfigError, match=r"cameras\.0\.fov"):
        load_building(bad)


def test_frames_are_a_pure_function_of_the_world_and_seed():
    spec = load_building(WORLD)
    a, b = BuildingWorld(spec), BuildingWorld(spec)
    for _ in range(20):
        a.step(0.1)
        b.step(0.1)
    va, vb = CameraView(spec, spec.cameras[0]), CameraView(spec, spec.cameras[0])
    assert np.array_equal(va.render(a.state()), vb.render(b.state()))


def test_robot_strips_appear_where_the_camera_sees_the_robot():
    spec = load_building(WORLD)
    w = BuildingWorld(spec)
    view = CameraView(spec, spec.cameras[0])  # A, over (1.5, 1.5), where r1 starts
    img = view.render(w.state())
    r1 = w.robots["r1"]
    assert view.sees(r1.x, r1.y, r1.spec.marker_height)
    red = (img[:, :, 2] > 200) & (img[:, :, 0] < 90)
    assert red.sum() > 100


def test_faults_kill_and_move_a_camera_and_partition_the_network(tmp_path):
    text = WORLD.read_text().replace("{name: B, x: 8.0, y: 1.5, z: 4.0, yaw: 1.5708, fov: 1.9}",
                                     "{name: B, x: 8.0, y: 1.5, z: 4.0, yaw: 1.5708, fov: 1.9, killed_at: 1.0}")
    text = text.replace("{name: C, x: 11.5, y: 6.0, z: 4.0, yaw: 0.0, fov: 1.9}",
                        "{name: C, x: 11.5, y: 6.0, z: 4.0, yaw: 0.0, fov: 1.9, moved_at: 1.0, move_yaw: 1.0}")
    text += "partitions:\n  - {at: 0.5, until: 2.0, group: [E]}\n"
    f = tmp_path / "w.yaml"
    f.write_text(text)
    spec = load_building(f)
    w = BuildingWorld(spec)
    views = {c.name: CameraView(spec, c) for c in spec.cameras}
    before = views["C"].render(w.state())
    assert views["B"].render(w.state()) is not None
    w.step(0.6)
    assert w.partitioned("E", "A") and not w.partitioned("A", "B")
    w.step(0.6)
    assert views["B"].render(w.state()) is None
    assert w.camera_yaw("C") == pytest.approx(1.0)
    assert not np.array_equal(before, views["C"].render(w.state()))
    w.step(1.0)
    assert not w.partitioned("E", "A")
