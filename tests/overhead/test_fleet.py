import math

import numpy as np
import pytest

from bench.overhead_eval import run_world, score
from fakes.overhead.world_file import world_from_dict
from tests.overhead.conftest import still_world, true_homography
from vision.overhead.fleet import FleetConfig, FleetTracker, IdentificationError


def _tracker(tb):
    return FleetTracker(FleetConfig(), true_homography(tb), tb.size)


def test_identification_names_cars_left_to_right():
    tb = still_world([{"x": 0.9, "y": 0.3}, {"x": 0.2, "y": 0.7}, {"x": 0.5, "y": 0.5, "colour": [30, 30, 32]}])
    reps = _tracker(tb).identify(tb.render(0.0, 0), ["left", "middle", "right"], 0.0)
    got = {r.name: round(r.x, 2) for r in reps}
    assert got == {"left": 0.2, "middle": 0.5, "right": 0.9}
    assert all(r.seen for r in reps)


def test_identification_with_the_wrong_count_says_both_counts():
    tb = still_world([{"x": 0.4, "y": 0.4}, {"x": 0.8, "y": 0.4}])
    with pytest.raises(IdentificationError, match="named 3 cars.*but 2"):
        _tracker(tb).identify(tb.render(0.0, 0), ["a", "b", "c"], 0.0)


def test_step_needs_identification_and_the_right_frame_size():
    tb = still_world([{"x": 0.4, "y": 0.4}])
    tr = _tracker(tb)
    with pytest.raises(IdentificationError, match="before identify"):
        tr.step(tb.render(0.0, 0), 0.0)
    tr.identify(tb.render(0.0, 0), ["a"], 0.0)
    with pytest.raises(ValueError, match="640x480"):
        tr.step(np.zeros((100, 100, 3), np.uint8), 0.1)


def _collisions(duration: float) -> dict:
    return {"duration": duration, "seed": 1, "cars": [
        # nose to tail at top speed, 2 mm apart
        {"name": "a", "path": {"type": "loop", "centre": [0.35, 0.45], "radii": [0.2, 0.16], "speed": 0.3, "phase": -1.5708}},
        {"name": "b", "colour": [30, 30, 32], "path": {"type": "loop", "centre": [0.35, 0.45], "radii": [0.2, 0.16],
                                                       "speed": 0.3, "phase": -1.36}},
        # opposite ways on lanes one car width apart: they brush past each other
        {"name": "c", "path": {"type": "waypoints", "points": [[0.7, 0.4], [1.1, 0.4]], "speed": 0.15}},
        {"name": "d", "colour": [40, 180, 60], "path": {"type": "waypoints", "points": [[1.1, 0.422], [0.7, 0.422]], "speed": 0.15}},
    ]}


def test_touching_twins_keep_their_names():
    run = run_world(world_from_dict(_collisions(3.0)))
    s = score(run)
    assert s.swaps == 0 and s.fp == 0
    assert s.tpr > 0.95
    assert s.mean(s.pos) < 3.0


def test_a_hidden_car_is_not_seen_not_guessed_and_comes_back_within_a_second():
    w = world_from_dict({"duration": 4.0, "cars": [{"name": "a", "path": {"type": "still", "x": 0.6, "y": 0.45}}],
                         "hands": [{"start": 0.5, "duration": 1.0, "start_at": [0.45, 0.45], "end_at": [0.75, 0.45], "hold": 1.0}]})
    run = run_world(w)
    hidden = [r[0] for r, t in zip(run.reports, run.truths) if t[0].covered == 1.0]
    assert hidden and not any(r.seen for r in hidden)
    assert all(math.isnan(r.x) for r in hidden)
    s = score(run)
    assert s.reacquire and max(s.reacquire) <= 1.0
    assert s.fp == 0


def test_window_search_cost_follows_the_fleet_not_the_image():
    # Detection runs only in the cars' windows: a few thousand pixels a frame, not 640 x 480.
    run = run_world(world_from_dict(_collisions(1.0)))
    st = run.tracker.stats
    assert st["window_px"] / st["frames"] < 0.1 * 640 * 480
