"""`robot drive configs/pwm.yaml` against a fake board that scales and has a dead zone as ArduPilot Rover does
(issue 10): the distance within 5 % at the speed asked, a turn within 2 deg, by ground truth."""

from __future__ import annotations

import math

import pytest

from robot.assemble import build_robot
from robot.config import load_config
from robot.drive import move
from tests.robot.bench_rig import CONFIGS


def _drive(forward: bool, amount: float):
    robot = build_robot(load_config(CONFIGS["pwm"], ["fake=true", "camera.fps=5"]))
    b = robot.world.body
    x0, y0, th0 = b.x, b.y, b.theta
    speeds: list[tuple[float, float]] = []
    robot.runner.observers.append(lambda now: speeds.append((b.v, b.w)))
    with robot:
        res = move(robot, forward, amount)
    true_d = math.hypot(b.x - x0, b.y - y0)
    true_t = math.degrees(math.atan2(math.sin(b.theta - th0), math.cos(b.theta - th0)))
    return res, true_d, true_t, speeds


def test_forward_one_metre_at_the_speed_asked() -> None:
    res, true_d, _, speeds = _drive(True, 1.0)
    assert res.done, res.why
    assert true_d == pytest.approx(1.0, rel=0.05)
    moving = sorted(abs(v) for v, _ in speeds if abs(v) > 1e-3)
    assert moving[len(moving) // 2] == pytest.approx(0.1, rel=0.1)  # asked 0.1 m/s (default); was 0.56-0.60
    assert moving[-1] < 0.15


def test_turn_ninety_degrees_within_two() -> None:
    res, _, true_t, speeds = _drive(False, 90.0)
    assert res.done, res.why  # the slow-down's last pulses no longer fall in the dead zone
    assert true_t == pytest.approx(90.0, abs=2.0)
    assert max(abs(w) for _, w in speeds) < math.radians(20.0) * 1.2  # asked 20 deg/s (default)


def test_an_overshoot_is_not_counted_as_reached() -> None:
    """The old m/s-per-us calibration on an ArduPilot board drives 4x too fast; with the board's own pose
    the overshoot is measured, and the move fails saying so (it used to count as reached)."""
    robot = build_robot(load_config(CONFIGS["pwm"], ["fake=true", "camera.fps=5", "base.board_scale=false",
                                                     "base.pose_source=board"]))
    with robot:
        res = move(robot, True, 0.5, speed=0.3)
    assert not res.done
    assert res.why.startswith("overshot: ") and "check its speed scale" in res.why
