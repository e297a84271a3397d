"""Issue 9: any exception in the MAVLink PWM driver's I/O is re-raised from the next call, naming the device,
and the motors go to neutral at once (not only when the board's RC override times out, 3 s later)."""

from __future__ import annotations

import threading

import pytest

from core.clock import RealClock
from core.errors import DeviceFailed
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.mavlink_pwm.driver import MavlinkPwmBase
from drivers.transport import open_port
from fakes.kinematics import EmptyWorld
from fakes.mavlink_pwm.firmware import FakeBoardConfig, make_fake
from fakes.mavlink_pwm.serve import SteppedBoard
from fakes.runner import RealTimeServer
from flaky import FlakyPort, explode_on
from mavlink_pwm_rig import Rig


def _last_throttle(core, since: float) -> int | None:
    got = [f["chan3_raw"] for t, kind, f in core.received if kind == "RC_CHANNELS_OVERRIDE" and t >= since]
    return got[-1] if got else None


def test_lockstep_session_failure_is_raised_naming_the_device_and_the_motors_go_neutral():
    r = Rig()
    try:
        r.driver.open()
        r.driver.drive(0.3, 0.0)
        r.run(1.0)
        assert r.core.outputs[2] > 1520  # forward: 0.3 m/s is 7.5 % of the board's scale
        explode_on(r.driver.session, b"BOOM")
        r.pair.write(b"BOOM")
        r.run(0.02)
        with pytest.raises(DeviceFailed, match="mavlink-pwm.*RuntimeError.*crafted") as info:
            r.driver.state()
        assert isinstance(info.value.cause, RuntimeError) and info.value.device == "mavlink-pwm"
        with pytest.raises(DeviceFailed):
            r.driver.drive(0.3, 0.0)
        t_fail = r.clock.now()
        r.run(0.05)
        assert _last_throttle(r.core, t_fail) == 1500  # written at once, not the board's 3 s override timeout
        r.run(1.0)
        assert r.core.outputs[0] == r.core.outputs[2] == 1500  # the board's ramp took it to neutral
    finally:
        r.close()


def test_reader_thread_non_port_error_is_raised_naming_the_device_and_the_motors_go_neutral():
    boards = []

    def core():
        boards.append(SteppedBoard(EmptyWorld(), make_fake(EmptyWorld(), FakeBoardConfig())))
        return boards[-1]

    server = RealTimeServer(core, pty=True).start()
    port = FlakyPort(open_port(server.address, baudrate=115200, timeout=0.05))
    drv = MavlinkPwmBase(MavlinkPwmConfig(port=server.address, connect_timeout=5.0), RealClock(), port=port)
    try:
        drv.open()
        drv.drive(0.4, 0.0)
        assert drv.wait_for(lambda st: len(st.extra["servo_us"]) >= 3 and st.extra["servo_us"][2] > 1520, 5.0)
        port.armed = True
        tick = threading.Event()  # never set: its timed wait paces the polling below
        with pytest.raises(DeviceFailed, match="mavlink-pwm.*ValueError") as info:
            for _ in range(300):  # the reader's next read raises (bounded: 3 s)
                drv.state()
                tick.wait(0.01)
        assert isinstance(info.value.cause, ValueError)
        board = boards[0].board
        for _ in range(200):  # neutral was written on the still-working port; the board ramps to it
            if board.outputs[0] == board.outputs[2] == 1500:
                break
            tick.wait(0.01)
        assert board.outputs[0] == board.outputs[2] == 1500
    finally:
        drv.close()
        server.stop()
