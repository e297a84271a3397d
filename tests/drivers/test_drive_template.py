"""DriveBase.drive() and PanTilt moves as template methods, on every real driver against its byte-level fake.

The base class checks closed, turns a non-finite value into a stop (logged
once) and clips to the limits before the driver's `_drive()` sees anything:
`drive(nan, 0)` on the MAVLink PWM base used to become full speed, and a
NaN rate on the VISCA head used to pan it at full speed to the left.
"""

from __future__ import annotations

import math
import os
import sys

import pytest

from core.errors import DeviceClosed

sys.path.insert(0, os.path.dirname(__file__))
import kobuki_rig  # noqa: E402
import mavlink_pwm_rig  # noqa: E402
import p2os_rig  # noqa: E402
import visca_rig  # noqa: E402

NAN, INF = float("nan"), float("inf")


def _p2os():
    r = p2os_rig.Rig()
    return r, r.driver, r.world.body, r.pump


def _kobuki():
    r = kobuki_rig.Rig()
    return r, r.driver, r.world.body, r.pump


def _mavlink():
    r = mavlink_pwm_rig.Rig()
    return r, r.driver, r.world.body, r.pump


BASES = {"p2os": _p2os, "kobuki": _kobuki, "mavlink-pwm": _mavlink}


@pytest.fixture(params=sorted(BASES))
def base(request):
    rig, drv, body, pump = BASES[request.param]()
    drv.open()

    def run(seconds: float, cmd: tuple[float, float] | None) -> None:
        """Steps of 10 ms, with `cmd` sent at 20 Hz as the loop would (None: nothing sent)."""
        for i in range(int(round(seconds / 0.01))):
            pump()
            drv.poll(rig.clock.now())
            if cmd is not None and i % 5 == 0:
                drv.drive(*cmd)

    yield drv, body, run
    rig.close()


@pytest.mark.parametrize("bad", [(NAN, 0.0), (0.0, NAN), (INF, 0.0), (-INF, 0.5)])
def test_non_finite_command_stops_the_wheels(base, bad, caplog):
    drv, body, run = base
    run(1.0, (0.2, 0.0))
    assert body.v > 0.1
    run(1.0, bad)
    assert abs(body.v) < 0.01 and abs(body.w) < 0.05
    assert caplog.text.count("is not finite; stopping instead") == 1


def test_limits_clip_before_the_driver_sees_the_command(base):
    drv, body, run = base
    run(2.0, (1e6, 0.0))
    assert 0.1 < body.v <= drv.limits.max_v * 1.02


def test_use_after_close_raises_device_closed(base):
    drv, _, _ = base
    drv.close()
    with pytest.raises(DeviceClosed, match=drv.name.split()[0]):
        drv.drive(NAN, 0.0)  # closed is checked first, even for a bad value


@pytest.fixture
def head():
    r = visca_rig.Rig()
    r.cam.open()
    yield r
    r.close()


@pytest.mark.parametrize("call", ["rate", "to"])
def test_non_finite_head_move_stops_the_head(head, call, caplog):
    head.cam.move_rate(0.5, 0.0)
    head.run(0.3)
    assert head.world.head.moving
    if call == "rate":
        head.cam.move_rate(NAN, 0.0)
    else:
        head.cam.move_to(0.0, INF)
    head.run(0.2)
    assert not head.world.head.moving
    assert "is not finite; stopping instead" in caplog.text


def test_head_rate_is_clipped_to_the_limits(head):
    top = head.cam.limits.max_pan_rate
    head.cam.move_rate(100.0, 0.0)
    head.run(0.1)
    p0 = head.world.head.pan
    head.run(0.1)  # well inside the pan range, so the end stop does not cut it short
    assert 0.5 * top * 0.1 < head.world.head.pan - p0 <= top * 0.1 * 1.05
    assert math.isfinite(head.cam.position().pan)
