"""The MAVLink PWM driver in REAL mode (reader thread, RealClock) against the fake served in real time:
over a pseudo-terminal and over UDP on 127.0.0.1 (the fake listens, the driver uses `udpout:`)."""

from __future__ import annotations

import argparse

import pytest

from core.clock import RealClock
from core.errors import DeviceTimeout
from drivers.mavlink_pwm.config import MavlinkPwmConfig
from drivers.mavlink_pwm.driver import MavlinkPwmBase
from fakes.mavlink_pwm import serve


def server(*argv: str):
    p = argparse.ArgumentParser()
    serve.add_arguments(p)
    srv = serve.make_server(p.parse_args(list(argv)))
    srv.start()
    return srv


def forward_outputs(st) -> bool:
    s = st.extra["servo_us"]
    return len(s) >= 3 and s[0] > 1520 and s[2] > 1520  # 0.4 m/s is 10 % of the board's 4 m/s: 1550 us


@pytest.mark.parametrize("where", ["pty", "udp"])
def test_real_mode_drives_and_stops(where):
    srv = server("--pty") if where == "pty" else server("--udp", "0")
    try:
        port = srv.address if where == "pty" else f"udpout:127.0.0.1:{srv.port}"
        drv = MavlinkPwmBase(MavlinkPwmConfig(port=port, connect_timeout=5.0), RealClock())
        with drv:
            assert drv.state().extra["armed"]
            drv.drive(0.4, 0.0)
            assert drv.wait_for(forward_outputs, 5.0) is not None
            drv.stop()
            assert drv.wait_for(lambda s: s.extra["servo_us"][0] == 1500, 5.0) is not None
            assert drv.state().battery_voltage is not None
        assert drv.closed
    finally:
        srv.stop()


def test_nobody_listening_on_udp_is_a_clear_timeout():
    srv = server("--udp", "0")
    port = srv.port
    srv.stop()  # nothing answers on that port any more
    drv = MavlinkPwmBase(MavlinkPwmConfig(port=f"udpout:127.0.0.1:{port}", connect_timeout=0.5), RealClock())
    with pytest.raises(DeviceTimeout, match="nothing arrived"):
        drv.open()
    drv.close()
