"""`robot run` with `behaviour: {type: navigate}`: a Pioneer (the real P2OS driver against its byte-level fake) guided over Zenoh.

The robot is configs/pioneer.yaml with `fake=true`, so every byte of its
base goes through the P2OS driver and fake firmware on a pseudo-terminal,
stepped in lockstep, through robot/loop.py. Beside it, a ceiling camera
agent (network.agent.CameraAgent, unchanged) looks down at the same room:
each 0.1 s of simulated time it renders the robot's LED marker where the
simulated body is, detects it, and talks to the robot over its own Zenoh
session, signed with the network's key. A request for a robot at a pixel
of the camera's view makes a call; the robot answers, takes the route and
drives by the `navigate` behaviour on its own odometry until the camera
says it arrived. When the camera dies mid-route, guidance goes stale and
the base is stopped.
"""

from __future__ import annotations

import io
import math
import os
import random
from pathlib import Path

import numpy as np
import pytest

zenoh = pytest.importorskip("zenoh")

from fakes.building.render import CameraView  # noqa: E402
from fakes.building.spec import load_building  # noqa: E402
from network.agent import AgentConfig, CameraAgent  # noqa: E402
from network.config import load_network_config, read_key  # noqa: E402
from network.messages import Guidance, Request  # noqa: E402
from network.sim import markers_of  # noqa: E402
from network.zenoh_bus import ZenohBus  # noqa: E402
from robot.config import load_config  # noqa: E402
from robot.run import run  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
GOAL = (6.0, 3.0)  # m, the call's place on the floor
START = (1.5, 3.0)

BUILDING = """\
seed: 1
width: 8.0
depth: 6.0
cameras:
  - {name: C, x: 4.0, y: 3.0, z: 4.0, yaw: 1.5708, fov: 1.9}
robots:
  - {name: r1, rows: [[R, R], [B, B]], waypoints: [[1.5, 3.0]], strip_length: 0.3, strip_width: 0.05}
"""
ROOM = """\
duration: 30.0
robot: {x: 1.5, y: 3.0, theta: 1.5708}
room: {width: 8.0, depth: 6.0}
"""


class CeilingCamera:
    """A camera agent over the robot's own world: renders the marker at the body's pose, speaks over Zenoh."""

    def __init__(self, net, spec, key: bytes, dies_when=None) -> None:
        self.cam = spec.cameras[0]
        self.view = CameraView(spec, self.cam)
        self.agent = CameraAgent(AgentConfig("C", 640, 480, net.persistence), markers_of(spec), peers=["C"])
        self.bus = ZenohBus(net, "C", 0, 1, key, Path.cwd())
        self.next_frame = 0.0
        self.requested = False
        self.dies_when = dies_when
        self.dead_at: float | None = None
        self.guidance: list[Guidance] = []
        self.world = None

    def attach(self, robot) -> None:
        self.world = robot.world
        robot.runner.observers.append(self.on_step)

    def goal_pixel(self) -> tuple[float, float]:
        uv = self.view.project(np.array([[GOAL[0], GOAL[1], 0.45]]))
        return float(uv[0, 0]), float(uv[0, 1])

    def on_step(self, now: float) -> None:
        if self.dead_at is not None or now < self.next_frame - 1e-9:
            return
        self.next_frame += 0.1
        if self.dies_when is not None and self.dies_when(self):
            self.dead_at = now
            return
        while not self.bus.inbox.empty():
            for reply in self.agent.on_message(self.bus.inbox.get_nowait(), now):
                self.bus.publish(reply)
        b = self.world.body
        state = {"t": now, "robots": [{"name": "r1", "x": b.x, "y": b.y, "theta": b.theta}], "people": [],
                 "lights": [], "cameras": {"C": {"alive": True, "yaw": self.cam.yaw}}}
        for m in self.agent.on_frame(self.view.render(state), now):
            if isinstance(m, Guidance):
                self.guidance.append(m)
            self.bus.publish(m)
        if not self.requested and "r1" in self.agent.latest and list(self.bus.session.info.peers_zid()):
            self.requested = True  # the robot is seen and its session is up: someone asks for it at GOAL
            u, v = self.goal_pixel()
            for reply in self.agent.on_message(Request("operator", now, "C", u, v), now):
                self.bus.publish(reply)

    def close(self) -> None:
        self.bus.close()


def _setup(tmp_path: Path, port: int):
    (tmp_path / "lab.yaml").write_text(BUILDING)
    (tmp_path / "room.yaml").write_text(ROOM)
    (tmp_path / "lab.key").write_bytes(os.urandom(24).hex().encode())
    (tmp_path / "network.yaml").write_text(f"name: lab\nworld: lab.yaml\nkey_file: lab.key\n"
                                           f"zenoh: {{base_port: {port}}}\n")
    cfg = load_config(ROOT / "configs" / "pioneer.yaml", [
        "fake=true", "behaviour={type: navigate}", f"network.config={tmp_path / 'network.yaml'}",
        "network.robot=r1", f"sim.world={tmp_path / 'room.yaml'}"])
    net = load_network_config(tmp_path / "network.yaml")
    return cfg, net, load_building(tmp_path / "lab.yaml"), read_key(net, tmp_path)


def _travelled(cam: CeilingCamera) -> float:
    b = cam.world.body
    return math.dist((b.x, b.y), START)


@pytest.mark.slow  # 30 s of simulated Pioneer and a ceiling camera (~6 s of wall time)
def test_a_pioneer_on_its_byte_level_fake_is_guided_over_zenoh_to_the_call(tmp_path):
    cfg, net, spec, key = _setup(tmp_path, random.randrange(20000, 60000, 10))
    cam = CeilingCamera(net, spec, key)
    try:
        code, summary = run(cfg, duration=30.0, out=io.StringIO(), status=False, attach=cam.attach)
    finally:
        cam.close()
    b = cam.world.body
    assert code == 0, summary
    assert cam.requested and cam.guidance, "the camera never saw the robot or never guided it"
    net_summary = summary["network"]
    assert net_summary["arrived"] and net_summary["arrived"][0].startswith("C-"), net_summary
    assert net_summary["rejected"] == 0
    # it went toward the call, by the camera's reckoning close enough to say so (120 px, ~1.9 m here)
    assert math.dist((b.x, b.y), GOAL) < 2.1 < math.dist(START, GOAL) - 2.0
    assert abs(b.v) < 1e-3 and abs(b.w) < 1e-3  # and stood still after arriving
    assert not summary["emergency_stops"], summary["emergency_stops"]


@pytest.mark.slow
def test_guidance_going_stale_stops_the_base(tmp_path):
    cfg, net, spec, key = _setup(tmp_path, random.randrange(20000, 60000, 10))
    cam = CeilingCamera(net, spec, key, dies_when=lambda c: c.guidance and _travelled(c) > 0.8)
    speeds: list[tuple[float, float, float]] = []

    def attach(robot):
        cam.attach(robot)
        robot.runner.observers.append(lambda now: speeds.append((now, robot.world.body.v, robot.world.body.x)))

    try:
        code, summary = run(cfg, duration=20.0, out=io.StringIO(), status=False, attach=attach)
    finally:
        cam.close()
    assert code == 0, summary
    assert cam.dead_at is not None, "the robot never set off"
    assert not summary["network"]["arrived"]
    moving = max(v for t, v, _ in speeds if t <= cam.dead_at)
    assert moving > 0.2  # it was driving when the camera died
    timeout = cfg.network.guidance_timeout
    # still driving on the last guidance inside the timeout, stopped (and staying stopped) soon after it
    after = [(t, v, x) for t, v, x in speeds if t >= cam.dead_at + timeout + 1.0]
    assert after and all(abs(v) < 1e-3 for _, v, _ in after), after[:5]
    assert after[-1][2] - after[0][2] == pytest.approx(0.0, abs=1e-3)
