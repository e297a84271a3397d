"""The real P2OS driver against the fake Pioneer firmware over a real pseudo-terminal."""

from __future__ import annotations

import math
import threading

import pytest

from core.clock import RealClock
from core.errors import DeviceClosed
from drivers.p2os.config import P2OSConfig
from drivers.p2os.driver import P2OS
from drivers.transport import open_port
from fakes.kinematics import EmptyWorld
from fakes.p2os.firmware import FakeP2OSConfig
from fakes.p2os.serve import SteppingCore
from fakes.runner import RealTimeServer
from p2os_rig import Rig, p3dx_world


def names(rig: Rig) -> list[str]:
    return [r.name for r in rig.core.received]


def test_handshake_identity_and_session_setup() -> None:
    with Rig() as rig:
        rig.driver.open()
        ident = rig.driver.identity()
        assert (ident["name"], ident["class"], ident["subclass"]) == ("fake-pioneer", "Pioneer", "p3dx-sh")
        assert ident["firmware"] == "ARCOS fake 1.0" and ident["serial"] == "FAKE-0001"
        info = rig.driver.info
        assert info.kind == "p2os" and info.model == "Pioneer p3dx-sh" and info.port == rig.pair.slave_path
        st = rig.driver.state()
        assert st.motors_enabled and st.battery_voltage == pytest.approx(12.6)
        assert rig.core.phase == "open" and rig.core.motors_enabled
        sent = names(rig)
        assert sent[:4] == ["SYNC0", "SYNC1", "SYNC2", "OPEN"]
        for cmd in ("CONFIG", "SONAR", "ENABLE"):
            assert cmd in sent
        assert rig.driver.limits.max_v == 0.5  # config cap below the model's and the CONFIG's
        rig.run(1.0)
        assert len(rig.driver.state().ranges) == 16  # the whole ring has fired within a second


def drive_to(rig: Rig, done, v: float, w: float, limit: float) -> None:
    t_end = rig.clock.now() + limit
    while not done(rig.driver.state()):
        assert rig.clock.now() < t_end, "manoeuvre did not finish"
        rig.driver.drive(v, w)
        rig.pump()
        rig.driver.poll(rig.clock.now())


def test_square_odometry_matches_true_pose_within_one_percent() -> None:
    with Rig() as rig:
        rig.driver.open()
        body = rig.world.body
        travelled = 0.0
        for side in range(4):
            s0 = rig.driver.state().pose
            drive_to(rig, lambda st: st.pose.distance_to(s0) >= 1.0, 0.4, 0.0, 10.0)
            rig.driver.stop()
            rig.run(1.0)
            travelled += rig.driver.state().pose.distance_to(s0)
            th0 = rig.driver.state().pose.theta
            target = th0 + math.pi / 2
            drive_to(rig, lambda st: math.remainder(st.pose.theta - target, 2 * math.pi) > -0.05, 0.0, 0.5, 10.0)
            rig.driver.stop()
            rig.run(1.0)
        pose = rig.driver.state().pose
        truth = (body.x, body.y, body.theta)
        err = math.hypot(pose.x - truth[0], pose.y - truth[1])
        assert travelled > 4.0
        assert err < 0.01 * travelled, (pose, truth)
        assert abs(math.remainder(pose.theta - truth[2], 2 * math.pi)) < 0.02
        assert rig.world.body.x ** 2 + rig.world.body.y ** 2 < 0.3 ** 2  # roughly back where it started


def test_keepalive_keeps_watchdog_quiet_and_command_timeout_stops_a_hung_loop() -> None:
    with Rig() as rig:
        rig.driver.open()
        rig.driver.drive(0.3, 0.0)
        rig.run(0.5)
        assert rig.world.body.v > 0.1
        rig.run(3.0)  # nobody calls drive(): the driver stops the base itself after command_timeout
        assert rig.world.body.v == 0.0
        assert not rig.core.watchdog_tripped  # PULSEs kept the link alive
        times = [r.t for r in rig.core.received]
        gaps = [b - a for a, b in zip(times, times[1:])]
        assert max(gaps) <= rig.config.pulse_interval + 2 * rig.dt
        vels = [r.value for r in rig.core.commands("VEL")]
        assert vels[0] == 300 and vels[-1] == 0


def test_firmware_watchdog_stops_robot_when_the_driver_falls_silent() -> None:
    with Rig() as rig:
        rig.driver.open()
        rig.driver.drive(0.3, 0.0)
        rig.run(2.0, each=lambda: rig.driver.drive(0.3, 0.0))  # 300 mm/s^2 firmware ramp
        assert rig.world.body.v == pytest.approx(0.3)
        rig.run(3.0, poll=False)  # driver wedged: no bytes at all
        assert rig.core.watchdog_tripped and rig.world.body.v == 0.0
        rig.driver.drive(0.3, 0.0)  # the next packet revives it at the last setpoint
        rig.run(2.0, each=lambda: rig.driver.drive(0.3, 0.0))
        assert rig.world.body.v == pytest.approx(0.3)


class WallWorld(EmptyWorld):
    """A wall across the floor at x = `wall`: sonar sees it, the bumper touches it."""

    def __init__(self, wall: float) -> None:
        super().__init__(p3dx_world().body)
        self.wall = wall

    def raycast(self, x: float, y: float, angle: float, max_range: float) -> float | None:
        c = math.cos(angle)
        if c <= 1e-6:
            return None
        d = (self.wall - x) / c
        return d if 0 <= d <= max_range else None

    def contacts(self) -> tuple[float, ...]:
        return (0.0,) if self.body.x + 0.21 >= self.wall else ()  # front of a P3-DX is 210 mm ahead

    def step(self, dt: float) -> None:
        self.body.blocked = bool(self.contacts())
        super().step(dt)


def test_bumper_stall_and_sonar_against_a_wall() -> None:
    with Rig(world=WallWorld(1.5)) as rig:
        rig.driver.open()
        rig.run(0.5)
        front = {round(math.degrees(r.angle)): r.distance for r in rig.driver.state().ranges}
        assert front[10] == pytest.approx((1.5 - 0.166) / math.cos(math.radians(10)), abs=0.01)
        assert front[-170] is None and front[90] is None
        bumped = []
        rig.run(6.0, each=lambda: (rig.driver.drive(0.3, 0.0), bumped.append(rig.driver.state().bumped)))
        st = rig.driver.state()
        assert any(bumped) and st.bumpers[2] and not any(st.bumpers[5:])  # middle front segment
        assert rig.world.body.x + 0.21 < 1.5 + 0.05 and rig.world.body.v == 0.0
        assert st.v == 0.0


def test_vel2_mode_drives_by_wheel_speeds() -> None:
    with Rig(drive_command="vel2") as rig:
        rig.driver.open()
        rig.run(2.0, each=lambda: rig.driver.drive(0.2, 0.3))
        v2 = rig.core.commands("VEL2")
        assert v2 and not rig.core.commands("VEL")
        st = rig.driver.state()
        assert st.v == pytest.approx(0.2, abs=0.03) and st.w == pytest.approx(0.3, abs=0.06)


def test_encoder_stream_and_close_stops_and_closes() -> None:
    with Rig(encoders=True) as rig:
        rig.driver.open()
        rig.run(1.0, each=lambda: rig.driver.drive(0.2, 0.0))
        left, right = rig.driver.state().extra["encoders"]
        assert left > 0 and right > 0
        rig.driver.close()
        rig.pump()
        assert [r.name for r in rig.core.received][-3:] == ["VEL", "RVEL", "CLOSE"]
        assert rig.core.phase == "sync" and not rig.core.motors_enabled
        with pytest.raises(DeviceClosed):
            rig.driver.drive(0.1, 0.0)
        rig.driver.close()  # idempotent


def test_real_mode_reader_thread_against_real_time_server() -> None:
    cfg = FakeP2OSConfig()
    server = RealTimeServer(lambda: SteppingCore(cfg), pty=True).start()
    try:
        port = open_port(server.address, baudrate=9600, timeout=0.05, exclusive=False)
        drv = P2OS(P2OSConfig(port=server.address), RealClock(), port=port)
        wake = threading.Event()
        try:
            drv.open()
            t0 = drv.state().timestamp
            deadline = RealClock().now() + 3.0
            while drv.state().timestamp < t0 + 0.25 and RealClock().now() < deadline:
                drv.drive(0.3, 0.0)
                wake.wait(0.02)
            st = drv.state()
            assert st.timestamp >= t0 + 0.25 and st.motors_enabled
            while st.v < 0.05 and RealClock().now() < deadline:
                drv.drive(0.3, 0.0)
                wake.wait(0.02)
                st = drv.state()
            assert st.v > 0.05
        finally:
            drv.close()
            port.close()
        assert drv.closed
    finally:
        server.stop()
