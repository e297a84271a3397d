"""`robot drive` reports the turn it made, unwrapped, and stops on a motor stall (issue 10)."""

from __future__ import annotations

import io
import re
from pathlib import Path

import pytest

from robot.assemble import build_robot
from robot.config import load_config
from robot.drive import move, report
from tests.robot.bench_rig import CONFIGS, body_pose, wall_world

FEW_FRAMES = ["camera.fps=5"]


@pytest.mark.parametrize("platform", ["sim", "pioneer"])
@pytest.mark.parametrize("amount", [360.0, 190.0, -200.0])
def test_turn_report_is_not_wrapped_at_180_deg(platform: str, amount: float) -> None:
    robot = build_robot(load_config(CONFIGS[platform], ["fake=true", *FEW_FRAMES]))
    with robot:
        res = move(robot, False, amount, speed=60.0)
    out = io.StringIO()
    report(res, out)
    assert res.done, res.why
    m = re.search(r"turned ([+-]\d+\.\d) deg", out.getvalue())
    assert m and float(m.group(1)) == pytest.approx(amount, abs=2.0), out.getvalue()


def test_a_stall_stops_the_drive_on_a_pioneer_without_a_bumper_ring(tmp_path: Path) -> None:
    """As the vendor's simulator: no bumper ring (CONFIG says 0 and 0), a collision shows only as stall bits."""
    robot = build_robot(load_config(CONFIGS["pioneer"], ["fake=true", f"sim.world={wall_world(tmp_path)}",
                                                         *FEW_FRAMES]))
    (link,) = [lk for lk in robot.runner.links if hasattr(lk.core, "cfg")]
    link.core.cfg.front_bumps = link.core.cfg.rear_bumps = 0  # the fake plays a robot with no ring fitted
    x0 = body_pose(robot.world)[0]
    with robot:
        res = move(robot, True, 1.0, speed=0.2)
    assert not res.done
    assert re.match(r"stopped: motor stall \(left and right wheel\): the base is pushing against something "
                    r"after 0\.\d+ m of 1 m", res.why), res.why
    assert res.stalls >= 1 and res.bumps == 0
    travelled = body_pose(robot.world)[0] - x0
    assert 0.3 < travelled < 0.6  # it reached the box (0.5 m ahead, less the body's radius) and stopped there
    assert robot.clock.now() < 15.0  # not pushing until the time limit
