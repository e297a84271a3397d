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


WALLED = """\
seed: 2
width: 10.0
depth: 6.0
blocks:
  - {{x0: 4.0, y0: 0.0, x1: 4.2, y1: 6.0, height: {height}}}   # a wall across the room
cameras:
  - {{name: A, x: 2.0, y: 3.0, z: 4.0, yaw: 1.5708, fov: 1.9}}
robots:
  - {{name: r1, rows: [[R, R], [B, B]], waypoints: [[{x}, 3.0], [{x}, 3.1]], speed: 0.0,
     strip_length: 0.3, strip_width: 0.05}}
"""


def _detections(tmp_path, height: float, x: float) -> tuple[bool, int]:
    """(the camera's geometry has the marker in view, frames in which the detector named r1) over 2 s."""
    from network.sim import markers_of
    from vision.markers.detector import MarkerDetector

    f = tmp_path / f"walled_{height}_{x}.yaml"
    f.write_text(WALLED.format(height=height, x=x))
    spec = load_building(f)
    w, view = BuildingWorld(spec), CameraView(spec, spec.cameras[0])
    det = MarkerDetector(markers_of(spec), 640, 480, persistence=10)
    found = 0
    for _ in range(20):
        w.step(0.1)
        found += any(s.robot == "r1" for s in det.process(view.render(w.state()), w.t))
    r1 = w.robots["r1"]
    return view.sees(r1.x, r1.y, r1.spec.marker_height), found


@pytest.mark.parametrize("x", [5.0, 6.0])
def test_a_camera_does_not_detect_a_robot_behind_a_wall(tmp_path, x):
    """Camera A at x = 2 m, 4 m up; a 2.5 m wall at x = 4 m; the robot beyond it is inside A's image
    geometry but behind the wall: never detected. The same wall drawn flat (height 0): detected."""
    in_frame, behind = _detections(tmp_path, 2.5, x)
    assert in_frame and behind == 0
    _, flat = _detections(tmp_path, 0.0, x)
    assert flat >= 10  # from the 10th frame on (persistence)


def test_a_camera_sees_over_a_wall_what_its_line_of_sight_clears(tmp_path):
    """The segment test, not a 'same side of the wall' rule: from 4 m up a 1 m wall hides only a strip behind it."""
    from fakes.building.render import segment_hits_box
    lo, hi = (4.0, 0.0, 0.0), (4.2, 6.0, 1.0)
    eye = (2.0, 3.0, 4.0)
    assert segment_hits_box(eye, (4.3, 3.0, 0.45), lo, hi)      # just behind it, low: hidden
    assert not segment_hits_box(eye, (6.0, 3.0, 0.45), lo, hi)  # further on: the sight line clears its top
    assert not segment_hits_box(eye, (3.9, 3.0, 0.45), lo, hi)  # in front of it
    spec_text = WALLED.format(height=1.0, x=6.0)
    f = tmp_path / "low.yaml"
    f.write_text(spec_text)
    spec = load_building(f)
    view = CameraView(spec, spec.cameras[0])
    assert view.visible(6.0, 3.0, 0.45) and not view.visible(4.3, 3.0, 0.45)
