"""A real base with a simulated camera (issue 10): the rendered camera follows where the real base went,
by its odometry, instead of a simulated body that nothing moves (the loop would run open loop)."""

from __future__ import annotations

import math

import pytest

from robot.assemble import build_robot
from robot.config import load_config
from robot.drive import move
from tests.robot.bench_rig import CONFIGS, TcpFake

pytestmark = pytest.mark.slow  # a whole robot in real time against a TCP fake


def test_the_simulated_body_follows_the_real_base_odometry() -> None:
    with TcpFake(subclass="p2dx") as fake:  # a real P2OS base as far as the robot knows (MobileSim's port)
        cfg = load_config(CONFIGS["pioneer"], [f"base.port={fake.address}", "camera.fake=true",
                                               "pantilt.fake=true", "camera.fps=5"])
        robot = build_robot(cfg)
        b = robot.world.body
        x0, y0, th0 = b.x, b.y, b.theta
        with robot:
            fwd = move(robot, True, 0.3, speed=0.3)
            turn = move(robot, False, 90.0, speed=30.0)
            seen = robot.camera.latest()
        real = fake.cores[-1].world.body  # where the fake "real" robot really is
    assert fwd.done and abs(math.degrees(turn.turned) - 90.0) < 10.0  # real time on a loaded machine: roughly
    # the world's body went as far, and turned as much, as the base did (its start pose is the world file's)
    assert math.hypot(b.x - x0, b.y - y0) == pytest.approx(math.hypot(real.x, real.y), abs=0.01)
    assert math.degrees(math.atan2(math.sin(b.theta - th0), math.cos(b.theta - th0))) == pytest.approx(
        math.degrees(real.theta), abs=1.0)
    assert math.hypot(b.x - x0, b.y - y0) > 0.25  # it did move (the drive's own accuracy is tested elsewhere)
    assert seen is not None
