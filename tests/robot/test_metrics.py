"""The run summary's figures of how the robot did: time in view, re-acquisition after each loss, distance by speed.

Ticks are fed as the loop makes them (TickRecord with a real Percept and a real
Frame carrying the renderer's ground truth), so the figures are checked
against a timeline written out by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

from behaviours.types import Command
from core.types import BaseState, Frame, Intrinsics
from fakes.render import FrameTruth, TargetPixels
from fakes.world import CameraPose
from robot.loop import TickRecord
from robot.metrics import SPEED_BINS, Metrics, format_summary
from vision.types import Percept, Rect, TargetEstimate

K = Intrinsics.from_fov(32, 24, 1.0)
PERIOD = 0.05


def _tick(now: float, seen: bool, pixels: int = 40, speed: float = 0.0, predicted: bool = False,
          truth: bool = True) -> TickRecord:
    targets = ()
    if seen or predicted:
        targets = (TargetEstimate(1, Rect(10, 10, 4, 4), (12.0, 12.0), 16.0, 0.0, 0.0, 1.0, predicted=predicted),)
    percept = Percept(now, targets=targets, followed_id=1 if targets else None)
    ft = None
    if truth:
        tp = TargetPixels("ball", (10, 10, 4, 4) if pixels else None, (12.0, 12.0), 1.0, 0.0, 0.0,
                          1.0 if pixels else 0.0, pixels, speed)
        ft = FrameTruth(now, CameraPose(0.0, 0.0, 0.4, 0.0, 0.0), (tp,))
    frame = Frame(np.zeros((24, 32, 3), np.uint8), now, int(now / PERIOD), K, truth=ft)
    return TickRecord(now, "follow", percept, BaseState(now), Command(0.0, 0.0), 0.001, False, frame)


def _run(timeline, distance=lambda t: 1.0) -> dict:
    """timeline: (seen, pixels, speed) per tick, 20 Hz from t = 0; truth distance from `distance(t)`."""
    m = Metrics(1.0, 0.25, truth=lambda now: (distance(now), 0.0))
    m.start = 0.0
    for i, (seen, pixels, speed) in enumerate(timeline):
        m(_tick(i * PERIOD, seen, pixels, speed))
    m.finish("duration")
    return m.summary(len(timeline), 0)


def test_share_in_view_is_ground_truth_pixels_and_share_seen_is_perception():
    # 10 ticks in view and seen, 6 in view but missed by perception, 4 out of view (and not seen)
    s = _run([(True, 40, 0.0)] * 10 + [(False, 40, 0.0)] * 6 + [(False, 0, 0.0)] * 4)
    assert s["target_in_view_share"] == pytest.approx(16 / 20)
    assert s["target_seen_share"] == pytest.approx(10 / 20)


def test_a_predicted_target_is_not_seen_and_hardware_has_no_in_view_share():
    m = Metrics(1.0, 0.25)
    m(_tick(0.0, True, truth=False))
    m(_tick(0.05, False, predicted=True, truth=False))
    s = m.summary(2, 0)
    assert s["target_seen_share"] == 0.5 and s["target_in_view_share"] is None
    assert s["distance_error_by_target_speed"] == []  # no ground-truth speed without a simulated camera


def test_reacquisition_time_of_each_loss_median_and_worst_and_a_loss_open_at_the_end():
    seen, lost = (True, 40, 0.0), (False, 0, 0.0)
    # losses of 3, 1 and 5 ticks (0.15, 0.05, 0.25 s), each ended by a sighting; then one still open (4 ticks)
    timeline = [seen] * 4 + [lost] * 3 + [seen] * 2 + [lost] + [seen] * 3 + [lost] * 5 + [seen] + [lost] * 4
    s = _run(timeline)
    ra = s["reacquire_time_s"]
    assert ra["count"] == 3 and s["times_lost"] == 4
    assert ra["median"] == pytest.approx(0.15) and ra["worst"] == pytest.approx(0.25)
    assert s["loss_at_end_s"] == pytest.approx(0.15)  # lost at the 4th-last tick, run ended at the last
    assert s["longest_loss_s"] == pytest.approx(0.25)


def test_never_lost_has_no_reacquisition_times():
    s = _run([(True, 40, 0.0)] * 5)
    assert s["reacquire_time_s"] == {"count": 0, "median": None, "worst": None} and s["loss_at_end_s"] is None


def test_distance_error_is_binned_by_the_targets_speed():
    # still target: held at the set distance; at 0.3 m/s the robot lags 0.4 m behind; at 0.7 m/s, 0.8 m
    timeline = [(True, 40, 0.0)] * 10 + [(True, 40, 0.3)] * 6 + [(True, 40, 0.7)] * 4

    def distance(t: float) -> float:
        i = round(t / PERIOD)
        return 1.0 if i < 10 else (1.4 if i < 16 else 1.8)

    bins = _run(timeline, distance)["distance_error_by_target_speed"]
    assert [(b["speed_min_mps"], b["speed_max_mps"], b["samples"]) for b in bins] == \
        [(0.0, 0.05, 10), (0.2, 0.4, 6), (SPEED_BINS[-1], None, 4)]
    still, walk, run = bins
    assert still["median_m"] == 0.0 and still["within_tolerance_share"] == 1.0
    assert walk["median_m"] == pytest.approx(0.4) and walk["mean_signed_m"] == pytest.approx(0.4)
    assert walk["within_tolerance_share"] == 0.0 and run["p95_m"] == pytest.approx(0.8)


def test_printed_summary_names_the_new_figures():
    s = _run([(True, 40, 0.3)] * 4 + [(False, 0, 0.3)] * 2 + [(True, 40, 0.3)] * 2)
    text = format_summary(s)
    assert "in view 75 %" in text and "re-acquired 1x" in text and "0.20-0.40 m/s" in text


def test_stop_latency_hazard_shortcut_agrees_with_casting_every_ray():
    """The clearance shortcut (no ray cast while nothing is within reach) never changes the hazard."""
    import math as _m

    from core.types import RangeReading
    from fakes.world import World
    from fakes.world_file import world_from_dict
    from robot.metrics import StopLatency

    w = World(world_from_dict({"room": {"width": 8, "depth": 6},
                               "obstacles": [{"shape": "box", "x": 5.0, "y": 3.0, "size": [1.0, 2.0]},
                                             {"shape": "cylinder", "x": 2.0, "y": 5.0, "radius": 0.5}]}))
    mounts = (RangeReading(0.0, None, 0.2, 0.0, 3.0), RangeReading(_m.radians(30), None, 0.18, 0.1, 3.0))
    fast, slow = StopLatency(w, 0.5, 40.0), StopLatency(w, 0.5, 40.0)
    fast.mounts = slow.mounts = mounts

    class NoClearance:  # the same world without the shortcut
        body = w.body

        def contacts(self):
            return w.contacts()

        def raycast(self, *a):
            return w.raycast(*a)

    slow.world = NoClearance()
    seen = set()
    for x in np.linspace(0.3, 7.7, 25):
        for y in np.linspace(0.3, 5.7, 19):
            for th in np.linspace(-_m.pi, _m.pi, 9):
                w.body.x, w.body.y, w.body.theta = float(x), float(y), float(th)
                h = fast.hazard()
                assert h == slow.hazard(), (x, y, th)
                seen.add(h)
    assert seen == {True, False}


def test_a_navigating_robot_s_summary_has_its_network_line_and_no_following_lines():
    s = _run([(True, 40, 0.3)] * 4)
    s["network"] = {"network": "building", "robot": "r1", "heard": 12, "sent": 3, "rejected": 0,
                    "arrived": ["C-1"], "route": ["D", "C"]}
    text = format_summary(s)
    assert "robot r1: heard 12 messages" in text and "arrived at C-1; on route D-C" in text
    assert "distance error" not in text and "time to first acquisition" not in text and "times lost" not in text
    assert "ticks:" in text and "distance error" in format_summary({k: v for k, v in s.items() if k != "network"})
