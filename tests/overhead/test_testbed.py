from pathlib import Path

import cv2
import numpy as np
import pytest

from core.errors import ConfigError
from fakes.overhead.testbed import Testbed as Bed, camera_homography
from fakes.overhead.world_file import load_world, world_from_dict

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("path", sorted((ROOT / "worlds/overhead").glob("*.yaml")), ids=lambda p: p.name)
def test_every_overhead_world_loads_and_renders(path):
    w = load_world(path)
    frame = Bed(w).render(0.0, 0)
    assert frame.shape == (w.camera.height, w.camera.width, 3)


def test_a_bad_key_is_named_by_its_path():
    with pytest.raises(ConfigError, match=r"cars\.0\.path\.speed"):
        world_from_dict({"cars": [{"name": "a", "path": {"type": "loop", "centre": [0.5, 0.5], "radii": [0.1, 0.1], "speed": -1}}]})
    with pytest.raises(ConfigError, match=r"cars\.0\.path"):
        world_from_dict({"cars": [{"name": "a", "path": {"type": "teleport"}}]})
    with pytest.raises(ConfigError, match=r"cars\.0: colour"):
        world_from_dict({"cars": [{"name": "a", "colour": [300, 0, 0], "path": {"type": "still", "x": 0.1, "y": 0.1}}]})


def test_rendering_is_deterministic_and_seeded():
    data = {"seed": 4, "cars": [{"name": "a", "path": {"type": "random", "region": [0.2, 0.2, 1.0, 0.7]}}]}
    a = Bed(world_from_dict(data)).render(1.3, 39)
    b = Bed(world_from_dict(data)).render(1.3, 39)
    assert np.array_equal(a, b)
    data["seed"] = 5
    assert not np.array_equal(a, Bed(world_from_dict(data)).render(1.3, 39))


def test_cars_are_above_the_threshold_and_the_projection_below():
    tb = Bed(world_from_dict({"lighting": [{"t": 0, "level": 0.8}, {"t": 1, "level": 1.25}], "cars": [
        {"name": "k", "colour": [30, 30, 32], "path": {"type": "still", "x": 0.6, "y": 0.45}}]}))
    for t in (0.0, 1.0):
        g = cv2.cvtColor(tb.render(t, 0), cv2.COLOR_BGR2GRAY)
        p = tb.H @ np.array([0.6 - 0.013, 0.45, 1.0])  # on the black car's body, behind the windscreen
        u, v = (p[:2] / p[2]).round().astype(int)
        assert g[v, u] > 115
        g[v - 15:v + 16, u - 15:u + 16] = 0
        assert np.percentile(g, 99.9) < 110


def test_camera_homography_centre_and_tilt():
    w = world_from_dict({})
    p = camera_homography(w) @ np.array([0.6, 0.45, 1.0])
    assert p[:2] / p[2] == pytest.approx((319.5, 239.5), abs=1e-6)
    w2 = world_from_dict({"camera": {"tilt": 5.0}})
    p2 = camera_homography(w2) @ np.array([0.6, 0.45, 1.0])
    assert abs(p2[1] / p2[2] - 239.5) > 20


def test_truth_moves_along_the_path_and_the_hand_covers():
    w = world_from_dict({"cars": [{"name": "a", "path": {"type": "waypoints", "points": [[0.2, 0.3], [1.0, 0.3]],
                                                           "speed": 0.2, "stops": [[1.0, 2.0], [3.0, 5.0]]}}],
                         "hands": [{"start": 3.0, "duration": 1.0, "start_at": [0.6, 0.5], "end_at": [0.6, 0.1], "hold": 0.5}]})
    tb = Bed(w)
    assert tb.truth(0.5)[0].x == pytest.approx(0.3, abs=1e-6) and tb.truth(0.5)[0].vx == pytest.approx(0.2)
    assert tb.truth(1.5)[0].x == pytest.approx(0.4, abs=1e-6) and tb.truth(1.5)[0].vx == 0.0
    assert tb.truth(2.5)[0].x == pytest.approx(0.5, abs=1e-6)
    covered = [tb.truth(t)[0].covered for t in np.arange(3.0, 4.6, 0.05)]
    assert max(covered) == 1.0 and covered[0] == 0.0
