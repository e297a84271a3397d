"""The Kobuki driver against the fake firmware over a real pty, in lockstep (deterministic, fast)."""

from __future__ import annotations

import math

import pytest

from core.errors import DeviceClosed
from core.types import Pose2D
from fakes.kinematics import DiffDriveBody, EmptyWorld
from fakes.kobuki.firmware import KobukiFakeOptions
from kobuki_rig import Rig


def base_controls(fake, since=0.0):
    return [r for r in fake.received if r.name == "base_control" and r.t >= since]


def test_open_reads_identity_and_first_state():
    with Rig() as rig:
        info = rig.driver.info
        assert info.firmware == "1.2.0"
        assert info.details["hardware_version"] == "1.0.4"
        assert info.serial == "1174405176-876230724-1112692821"
        assert info.details["wheel_pid"] == {"type": "factory", "p": 100.0, "i": 0.1, "d": 2.0}
        st = rig.driver.state()
        assert st.battery_voltage == pytest.approx(16.0)
        assert 0.8 < st.battery_fraction < 0.95
        assert st.bumpers == (False, False, False) and st.wheel_drops == (False, False)
        # the driver asked for the identity and nothing else beyond base control
        names = {r.name for r in rig.fake.received}
        assert names <= {"request_extra", "get_controller_gain", "base_control"}
        assert rig.fake.received[0].fields.get("flags", 0x0B) == 0x0B


def test_drive_straight_and_pure_rotation_on_the_wire():
    with Rig() as rig:
        rig.driver.drive(0.2, 0.0)
        rig.run(0.05)
        assert base_controls(rig.fake)[-1].fields == {"speed": 200, "radius": 0}
        rig.driver.drive(0.0, 1.0)
        rig.run(0.05)
        assert base_controls(rig.fake)[-1].fields == {"speed": 115, "radius": 1}
        rig.driver.drive(5.0, 0.0)  # clipped to the Kobuki's 0.7 m/s
        rig.run(0.05)
        assert base_controls(rig.fake)[-1].fields == {"speed": 700, "radius": 0}


def test_refresh_keeps_a_held_command_alive_past_the_fake_watchdog():
    with Rig(options=KobukiFakeOptions(watchdog=0.3), command_timeout=5.0) as rig:
        rig.driver.drive(0.3, 0.0)
        t0 = rig.clock.now()
        rig.run(2.0)
        sent = [r.t for r in base_controls(rig.fake, t0)]
        assert max(b - a for a, b in zip(sent, sent[1:])) <= rig.config.refresh_interval + 0.011
        assert rig.world.body.v == pytest.approx(0.3, abs=0.01)


def test_driver_command_timeout_stops_the_base():
    with Rig(command_timeout=0.6) as rig:
        rig.driver.drive(0.3, 0.0)
        rig.run(0.5)
        assert rig.world.body.v == pytest.approx(0.3, abs=0.01)
        rig.run(1.0)  # no more drive() calls
        assert base_controls(rig.fake)[-1].fields == {"speed": 0, "radius": 0}
        assert rig.world.body.v == pytest.approx(0.0, abs=1e-6)


def test_fake_watchdog_stops_the_wheels_when_commands_stop():
    with Rig(options=KobukiFakeOptions(watchdog=0.5), command_timeout=10.0, refresh_interval=1.0) as rig:
        rig.driver.drive(0.3, 0.0)
        rig.run(0.4)
        assert rig.world.body.v == pytest.approx(0.3, abs=0.01)
        t_last = base_controls(rig.fake)[-1].t
        for _ in range(100):  # a hung host: nobody services the driver, so no refresh goes out
            rig.pump()
        assert base_controls(rig.fake)[-1].t == t_last
        assert rig.world.body.v == pytest.approx(0.0, abs=1e-6)


def test_square_odometry_matches_the_true_pose_within_one_percent():
    with Rig(dt=0.01) as rig:
        drv, body = rig.driver, rig.world.body
        for _ in range(4):
            start = drv.state().pose
            rig.run(10.0, lambda now: drv.drive(0.3, 0.0) or drv.state().pose.distance_to(start) >= 1.0)
            drv.stop()
            rig.run(0.5)
            th0 = drv.state().pose.theta
            rig.run(10.0, lambda now: drv.drive(0.0, 0.8)
                    or math.remainder(drv.state().pose.theta - th0, 2 * math.pi) >= math.pi / 2 - 0.02)
            drv.stop()
            rig.run(0.5)
        odo = drv.state().pose
        travelled = drv.state().extra["distance"]
        assert travelled > 3.9
        truth = Pose2D(body.x, body.y, body.theta)
        assert odo.distance_to(truth) <= 0.01 * travelled
        assert abs(math.remainder(odo.theta - truth.theta, 2 * math.pi)) < 0.01
        assert truth.distance_to(Pose2D()) < 0.3  # it did drive round a square


def test_encoder_and_timestamp_wrap_during_a_run():
    opts = KobukiFakeOptions(encoder_start=(65000, 65300), timestamp_start=65000)
    with Rig(options=opts, heading="encoders") as rig:
        rig.run(1.0, lambda now: rig.driver.drive(0.5, 0.0))
        st = rig.driver.state()
        assert st.extra["firmware_time_ms"] < 65000  # wrapped
        assert st.pose.x == pytest.approx(rig.world.body.x, abs=0.002)
        assert st.v == pytest.approx(rig.world.body.v, abs=0.02)
        assert abs(st.pose.theta) < 1e-3


class BumpWorld(EmptyWorld):
    """A wall ahead at x = 0.5 m and a drop on the floor beyond y = 0.4 m (for the cliff sensors)."""

    def __init__(self):
        super().__init__(DiffDriveBody())
        self.wall_x = 0.5

    def contacts(self):
        return (0.0,) if self.body.x + 0.175 >= self.wall_x else ()

    def cliff_at(self, x, y):
        return y > 0.4

    def step(self, dt):
        self.body.blocked = bool(self.contacts())
        super().step(dt)


def test_bumper_event_and_the_fake_does_not_stop_itself():
    rig = Rig(world=BumpWorld())
    with rig:
        rig.run(5.0, lambda now: rig.driver.drive(0.2, 0.0) or rig.driver.state().bumped)
        st = rig.driver.state()
        assert st.bumpers == (False, True, False)
        ev = [e for e in rig.driver.events() if e.kind == "bumper"]
        assert ev and ev[-1].which == "centre" and ev[-1].active
        assert rig.fake.target == (0.2, 0.2)  # firmware >= 1.1.2 has no safety controller: the host must stop


def test_cliff_and_wheel_drop_events():
    world = BumpWorld()
    world.body.theta = math.pi / 2
    world.wall_x = 100.0
    with Rig(world=world) as rig:
        rig.run(5.0, lambda now: rig.driver.drive(0.2, 0.0) or rig.driver.state().cliff)
        st = rig.driver.state()
        assert st.cliffs == (False, True, False)  # the centre sensor reaches the edge first
        assert st.extra["cliff_adc"][1] < 1000
        assert any(e.kind == "cliff" and e.active for e in rig.driver.events())
        rig.fake.wheel_drop[0] = True
        rig.run(0.05)
        assert rig.driver.state().wheel_drops == (True, False)
        assert [(e.kind, e.which) for e in rig.driver.events()] == [("wheel_drop", "left")]


def test_sounds_through_speaker():
    with Rig() as rig:
        rig.driver.play("recharge")
        rig.driver.say("error")
        rig.driver.say("hello there")  # no speech: the button chirp
        rig.driver.beep(440.0, 0.1)
        rig.run(0.03)
        assert [s[1:] for s in rig.fake.sounds] == [("sequence", 2), ("sequence", 4), ("sequence", 3),
                                                     ("tone", pytest.approx((440.0, 0.1), rel=1e-3))]


def test_close_stops_and_use_after_close_names_the_device():
    rig = Rig()
    rig.driver.open()
    rig.driver.drive(0.3, 0.2)
    rig.run(0.1)
    rig.driver.close()
    rig.pair.settle()
    rig.link.poll(rig.clock.now())
    assert base_controls(rig.fake)[-1].fields == {"speed": 0, "radius": 0}
    rig.driver.close()  # idempotent
    rig.pair.close()
    with pytest.raises(DeviceClosed, match="kobuki"):
        rig.driver.drive(0.1, 0.0)
