"""Shared helpers: small worlds rendered by the simulated testbed."""

from __future__ import annotations

import numpy as np
import pytest

from fakes.overhead.testbed import Testbed
from fakes.overhead.world_file import world_from_dict
from vision.overhead.calibrate import Homography


def still_world(cars: list[dict], **extra) -> Testbed:
    data = {"cars": [{"name": c.get("name", f"c{i}"), "colour": c.get("colour", [235, 235, 230]),
                      "path": {"type": "still", "x": c["x"], "y": c["y"], "heading": c.get("heading", 0.0)}}
                     for i, c in enumerate(cars)]}
    data.update(extra)
    return Testbed(world_from_dict(data))


def true_homography(tb: Testbed) -> Homography:
    return Homography(np.linalg.inv(tb.H))


@pytest.fixture
def tilted() -> dict:
    return {"camera": {"tilt": 4.0, "roll": -3.0, "yaw": 7.0, "offset": [0.05, -0.03]}}
