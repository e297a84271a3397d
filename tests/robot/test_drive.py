"""`robot drive` on every platform: odometry moves end on target and agree with the world's ground truth."""

from __future__ import annotations

import io
import math
import re
import time
from pathlib import Path

import pytest

from robot.assemble import build_robot
from robot.cli import main
from robot.config import load_config
from robot.drive import move, report
from tests.robot.bench_rig import CONFIGS, TcpFake, body_pose, wall_world, wrap


FEW_FRAMES = ["camera.fps=5"]  # drive does not look: fewer rendered frames keep the tests quick


def _printed(text: str) -> tuple[float, float]:
    m = re.search(r"travelled (\d+\.\d+) m, turned ([+-]\d+\.\d) deg", text)
    assert m, text
    return float(m.group(1)), float(m.group(2))


@pytest.mark.parametrize("platform", ["pioneer", "kobuki", "pwm", "sim"])
@pytest.mark.parametrize("forward, amount", [(True, 0.5), (False, 90.0)])
def test_drive_ends_on_target_and_agrees_with_ground_truth(platform: str, forward: bool, amount: float) -> None:
    robot = build_robot(load_config(CONFIGS[platform], ["fake=true", *FEW_FRAMES]))
    x0, y0, th0 = body_pose(robot.world)
    with robot:
        res = move(robot, forward, amount)
    x1, y1, th1 = body_pose(robot.world)
    out = io.StringIO()
    report(res, out)
    dist, turned = _printed(out.getvalue())
    assert res.done, res.why
    true_dist, true_turn = math.hypot(x1 - x0, y1 - y0), math.degrees(wrap(th1 - th0))
    if forward:
        # on target by odometry: 2 % or 1 cm, whichever is larger
        assert abs(res.distance - amount) <= max(0.02 * amount, 0.01), out.getvalue()
        assert abs(dist - true_dist) <= 0.01 * true_dist, (dist, true_dist)
        assert abs(turned) < 1.0 and abs(true_turn) < 1.0
    else:
        assert abs(math.degrees(res.turned) - amount) <= max(0.02 * amount, 1.0), out.getvalue()
        assert abs(turned - true_turn) <= max(0.01 * abs(true_turn), 0.1), (turned, true_turn)
        assert dist < 0.01 and true_dist < 0.01
    start = re.search(r"start pose: x ([+-]\d+\.\d+) m, y ([+-]\d+\.\d+) m", out.getvalue())
    end = re.search(r"end pose: +x ([+-]\d+\.\d+) m, y ([+-]\d+\.\d+) m", out.getvalue())
    assert start and end  # the printed poses are the ones the distance came from
    assert math.hypot(float(end[1]) - float(start[1]), float(end[2]) - float(start[2])) == pytest.approx(dist, abs=0.002)


def test_drive_backwards_and_right_turns_by_sign() -> None:
    robot = build_robot(load_config(CONFIGS["kobuki"], ["fake=true", *FEW_FRAMES]))
    x0, _, th0 = body_pose(robot.world)
    with robot:
        back = move(robot, True, -0.2, speed=0.15)
        right = move(robot, False, -45.0, speed=40.0)
    assert back.done and right.done
    assert back.distance == pytest.approx(0.2, abs=0.01)
    assert robot.world.body.x < x0 - 0.19  # it went back, not forward (the robot starts facing +x)
    assert math.degrees(right.turned) == pytest.approx(-45.0, abs=1.0)
    assert math.degrees(wrap(robot.world.body.theta - th0)) == pytest.approx(-45.0, abs=1.0)


@pytest.mark.parametrize("platform", ["pioneer", "kobuki", "sim"])
def test_a_bumper_stops_the_drive_with_a_clear_message(platform: str, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    world = wall_world(tmp_path)
    code = main(["drive", CONFIGS[platform], "--set", "fake=true", "--set", f"sim.world={world}",
                 "--forward", "1.0", "--speed", "0.2"])
    cap = capsys.readouterr()
    assert code == 3, cap.out + cap.err
    assert re.search(r"drive stopped: bumper \d \((centre|front \d of 5)\) pressed after 0\.\d+ m of 1 m; "
                     r"the base was stopped", cap.err), cap.err
    dist, _ = _printed(cap.out)
    assert 0.3 < dist < 0.7  # stopped at the box (0.7 m ahead less the body radius), not at 1 m
    assert "Traceback" not in cap.err


def test_a_base_without_bumpers_stops_on_its_forward_ranger(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    robot = build_robot(load_config(CONFIGS["pwm"], ["fake=true", f"sim.world={wall_world(tmp_path, sonar=True)}",
                                                     *FEW_FRAMES]))
    x0 = robot.world.body.x
    with robot:
        res = move(robot, True, 1.0, speed=0.2)
    assert not res.done and "range sensor 0 sees an obstacle" in res.why
    box_face = 2.75 - 0.05
    assert robot.world.body.x + robot.world.body.radius < box_face  # stopped short of the box, never touched it
    assert robot.world.body.x - x0 > 0.1
    out = io.StringIO()
    report(res, out)
    assert "dead-reckoning" in out.getvalue()  # the user is told the distance is commanded, not measured


def test_drive_refuses_to_start_against_a_pressed_bumper(tmp_path: Path) -> None:
    robot = build_robot(load_config(CONFIGS["sim"], [f"sim.world={wall_world(tmp_path)}", *FEW_FRAMES]))
    with robot:
        first = move(robot, True, 1.0, speed=0.3)
        again = move(robot, True, 0.2)
        back = move(robot, True, -0.2)
        forward_again = move(robot, True, 0.1)
    assert not first.done and "bumper" in first.why
    assert not again.done and again.why.startswith("refused: bumper") and again.distance < 0.005
    assert back.done, back.why  # backing off a pressed bumper is allowed
    assert forward_again.done, forward_again.why


def test_bad_move_arguments_are_config_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["drive", CONFIGS["sim"], "--forward", "0"]) == 2
    assert main(["drive", CONFIGS["sim"], "--turn", "30", "--speed", "-5"]) == 2
    err = capsys.readouterr().err
    assert "--forward: 0.0 is not a move" in err and "argument --speed: '-5' is out of range: expected a number > 0" in err


@pytest.mark.slow  # a real-time drive against a TCP fake
def test_drive_mixed_real_base_over_tcp_in_real_time(capsys: pytest.CaptureFixture[str]) -> None:
    """`robot drive` with a real P2OS driver against the standalone TCP fake (as MobileSim), camera and head simulated."""
    with TcpFake(subclass="p2dx") as fake:  # the robot configs/pioneer.yaml describes
        t0 = time.monotonic()
        code = main(["drive", CONFIGS["pioneer"], "--set", f"base.port={fake.address}", "--set", "camera.fake=true",
                     "--set", "pantilt.fake=true", "--forward", "0.3", "--speed", "0.2"])
        wall = time.monotonic() - t0
        world = fake.cores[-1].world
        true_dist = math.hypot(world.body.x, world.body.y)
    cap = capsys.readouterr()
    assert code == 0, cap.out + cap.err
    dist, turned = _printed(cap.out)
    assert abs(dist - 0.3) <= 0.01 and abs(turned) < 1.0
    assert abs(dist - true_dist) <= 0.01 * true_dist, (dist, true_dist)
    assert wall >= 1.5  # 0.3 m at 0.2 m/s cannot take less in real time: the driver ran on the real clock


@pytest.mark.slow  # a whole simulated robot opened and driven
def test_ctrl_c_during_the_move_stops_the_base_and_exits_130(monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    """Ctrl-C mid-move exits 130 as every other command does (the docs' exit table), not 3 (a move cut short).

    The signal is sent to this very process once the robot is open and the move is starting, so it
    lands in the move loop, not in open().
    """
    import os
    import signal

    import robot.drive as drive_mod

    real_move = drive_mod.move

    def move_after_ctrl_c(*args: object, **kwargs: object) -> object:
        os.kill(os.getpid(), signal.SIGINT)
        return real_move(*args, **kwargs)

    monkeypatch.setattr(drive_mod, "move", move_after_ctrl_c)
    code = main(["drive", CONFIGS["sim"], "--forward", "1.0", "--set", FEW_FRAMES[0]])
    cap = capsys.readouterr()
    assert code == 130, cap.out + cap.err
    assert "interrupted (Ctrl-C)" in cap.out
    assert cap.err.count("the base was stopped") == 1, cap.err
