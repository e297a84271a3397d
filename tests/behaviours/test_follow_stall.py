"""A motor stall is an obstacle for the follow behaviour (issue 10): a Pioneer with no bumper ring reports
a collision only by its stall bits."""

from __future__ import annotations

from behaviours.follow import FollowBehaviour
from behaviours.follow_config import FollowConfig, ObstacleConfig
from core.types import BaseState, Pose2D

from test_follow import RATE, percept, target


def test_stall_stops_at_once_and_waits_for_clear() -> None:
    b = FollowBehaviour(FollowConfig(obstacle=ObstacleConfig(clear_hold=1.0)), RATE)
    t, cmd = 0.0, None

    def run(seconds: float, stalled: tuple[bool, ...]) -> None:
        nonlocal t, cmd
        for _ in range(int(round(seconds * RATE))):
            t += 1.0 / RATE
            cmd = b.step(percept(t, target(0, 2.0)), BaseState(t, Pose2D(), bumpers=(), stalled=stalled), t)

    run(2.5, (False, False))
    assert cmd.v > 0.1 and b.state == "follow"
    run(0.05, (True, False))  # one tick with the left motor stalled
    assert b.state == "wait_on_obstacle" and cmd.v == 0.0 and cmd.w == 0.0
    run(1.2, (False, False))
    assert b.state in ("centre", "follow")

