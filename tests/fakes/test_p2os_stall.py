"""The fake Pioneer reports a collision as the vendor's simulator does (issue 10): stall bits while it drives
into something, bumper bits only where a ring is fitted (AMRISim's p3dx reports FrontBumps = RearBumps = 0)."""

from __future__ import annotations

import struct

import pytest

from fakes.kinematics import DiffDriveBody
from fakes.p2os.firmware import FakeP2OSConfig, make_fake
from fakes.world import World
from fakes.world_file import world_from_dict

from test_p2os_firmware import ENABLE1, OPEN, PULSE, SYNC0, SYNC1, SYNC2, cmd

WALL_AHEAD = {"duration": 10.0, "robot": {"x": 1.0, "y": 1.5, "theta": 0.0},
              "room": {"width": 1.6, "depth": 3.0}}  # the east wall 0.6 m ahead of the body centre


class WallBench:
    def __init__(self, cfg: FakeP2OSConfig, dt: float = 0.01) -> None:
        self.world = World(world_from_dict(dict(WALL_AHEAD)),
                           body=DiffDriveBody(wheel_base=0.357, radius=0.25, max_accel=2.0, max_angular_accel=8.0))
        self.fw = make_fake(self.world, cfg)
        self.t, self.dt = 0.0, dt
        self.sips: list[bytes] = []
        for p in (SYNC0, SYNC1, SYNC2, OPEN, ENABLE1):
            self.fw.feed(p, self.t)
            self.step()

    def step(self) -> None:
        self.t += self.dt
        self.world.step(self.dt)
        self.sips += [p for p in self.fw.poll(self.t) if p[3] in (0x32, 0x33)]

    def run(self, seconds: float, keepalive: bytes = PULSE) -> None:
        for k in range(int(round(seconds / self.dt))):
            if k % 25 == 0:
                self.fw.feed(keepalive, self.t)
            self.step()

    def stallbump(self) -> int:
        return struct.unpack_from("<H", self.sips[-1], 4 + 11)[0]


def test_no_bumper_ring_pushing_a_wall_sets_both_stall_bits_and_no_bumper_bits():
    b = WallBench(FakeP2OSConfig(front_bumps=0, rear_bumps=0))
    b.fw.feed(cmd(11, 300), b.t)  # VEL 300 mm/s toward the wall
    b.run(0.5)
    assert b.stallbump() == 0  # still on its way
    b.run(3.0, keepalive=cmd(11, 300))
    assert b.world.contacts(), "the body should be touching the wall by now"
    assert b.stallbump() == 0x0101  # left (bit 0) and right (bit 8) stalled, no bumper segment
    assert b.world.body.x == pytest.approx(1.6 - 0.25, abs=0.01)  # pressed against it, not through it
    b.fw.feed(cmd(11, 0), b.t)  # stop pushing: the stall clears
    b.run(0.3, keepalive=cmd(11, 0))
    assert b.stallbump() == 0


def test_backing_into_a_wall_stalls_too():
    spec = dict(WALL_AHEAD, robot={"x": 0.6, "y": 1.5, "theta": 0.0})  # west wall 0.6 m behind
    b = WallBench(FakeP2OSConfig(front_bumps=0, rear_bumps=0))
    b.world = World(world_from_dict(spec), body=b.world.body)
    b.fw.world = b.world
    b.fw.feed(cmd(11, -300), b.t)
    b.run(3.0, keepalive=cmd(11, -300))
    assert b.stallbump() == 0x0101


def test_a_fitted_ring_reports_the_segment_and_bump_stalls():
    b = WallBench(FakeP2OSConfig(front_bumps=5, rear_bumps=5))
    b.fw.feed(cmd(11, 300), b.t)
    b.run(3.0, keepalive=cmd(11, 300))
    sb = b.stallbump()
    stalls = [struct.unpack_from("<H", p, 15)[0] & 0x0101 for p in b.sips]
    assert 0x0101 in stalls  # bump-stall reports a stall when the command meets the bumper
    assert sb & (1 << (9 + 2))  # front segment 3 of 5, the middle one, pressed
    assert not sb & 0x00FE  # nothing on the rear ring
