"""Faults (issue 4 point 7): a camera that never ACKs, buffer-full storms, refusals, silence, a pulled cable."""

from __future__ import annotations

import logging
import math

import pytest

from core.errors import DeviceError, DeviceTimeout, PortError, ProtocolError
from fakes.visca.camera import FakeOptions
from visca_rig import Rig


def _open(options: FakeOptions, model: str | None = None, **config) -> Rig:
    r = Rig(model=model or options.model, options=options, **config)
    r.cam.open()
    return r


def test_camera_that_never_acks_gives_a_timeout_not_a_hang():
    r = _open(FakeOptions(no_ack=True), ack_timeout=0.2, retries=2)
    try:
        r.cam.move_to(0.3, 0.0)
        with pytest.raises(DeviceTimeout, match="no answer to AbsolutePosition after 3 tries"):
            r.run(2.0)
        assert r.names().count("AbsolutePosition") == 3  # first try + 2 retransmissions, then given up
        r.run(0.3)  # the driver keeps polling the position afterwards
        assert r.cam.position().timestamp > r.clock.now() - 0.25
    finally:
        r.close()


def test_short_buffer_full_storm_is_retried_and_logged(caplog):
    caplog.set_level(logging.WARNING)
    r = _open(FakeOptions(buffer_full=2), retries=3)
    try:
        r.cam.move_to(math.radians(30), 0.0)
        r.run(0.6)
        assert r.camera.buffer_full_sent == 2
        assert "command buffer is full" in caplog.text
        assert r.cam.position().pan == pytest.approx(math.radians(30), abs=1e-3)
    finally:
        r.close()


def test_long_buffer_full_storm_gives_up_with_a_clear_error_then_recovers():
    r = _open(FakeOptions(buffer_full=5), retries=2)
    try:
        r.cam.move_to(math.radians(30), 0.0)
        with pytest.raises(DeviceError, match="gave up on AbsolutePosition after 2 retries: the camera's command"):
            r.run(1.0)
        r.run(0.1)
        r.cam.move_to(math.radians(-10), 0.0)  # storm over (5 refusals used up): works again
        r.run(0.5)
        assert r.cam.position().pan == pytest.approx(math.radians(-10), abs=1e-3)
    finally:
        r.close()


def test_not_executable_when_in_standby_is_retried_then_reported():
    r = _open(FakeOptions(powered=False), retries=1)
    try:
        r.cam.move_to(0.2, 0.0)
        with pytest.raises(DeviceError, match="cannot execute it now"):
            r.run(1.0)
        assert r.names().count("AbsolutePosition") == 2
    finally:
        r.close()


def test_syntax_error_names_the_command_and_suspects_the_model():
    # configured as a D70 (tilt speed byte up to 17) but the camera is a D100 (tilt up to 14)
    r = Rig(model="EVI-D70", options=FakeOptions(model="EVI-D100"))
    try:
        r.cam.open()  # a model mismatch is only a warning
        r.cam.move_to(0.0, 0.1)
        with pytest.raises(ProtocolError, match=r"AbsolutePosition \(81 01 06 02 18 17.*syntax error.*model"):
            r.run(0.3)
    finally:
        r.close()


def test_silent_camera_fails_open_with_a_hint():
    r = Rig(open_timeout=0.5)
    r.link.alive = False  # nobody on the other end of the cable
    try:
        with pytest.raises(DeviceTimeout, match="AddressSet.*cross type"):
            r.cam.open()
        assert r.clock.now() < 1.0
    finally:
        r.pair.close()


def test_wrong_address_is_reported_at_open():
    r = Rig(address=2)
    try:
        with pytest.raises(DeviceError, match="1 camera.*no camera at address 2"):
            r.cam.open()
    finally:
        r.pair.close()


def test_pulled_cable_is_reported_from_the_next_call():
    r = _open(FakeOptions())
    r.cam.move_rate(0.2, 0.0)
    r.run(0.1)
    r.link.hang_up()
    with pytest.raises(PortError):
        r.run(0.5)
    with pytest.raises(PortError):
        r.cam.position()
    r.cam.close()  # never raises for a dead device
