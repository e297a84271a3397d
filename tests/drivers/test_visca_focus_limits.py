"""The VISCA driver's focus and pan-tilt limit commands against the fake camera over a pty (issue 10)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from core.errors import DeviceError
from drivers.visca import codec
from visca_rig import Rig


@pytest.fixture
def rig():
    r = Rig()
    r.cam.open()
    yield r
    r.close()


def test_manual_focus_far_near_stop_and_direct(rig):
    cam, fake = rig.cam, rig.camera
    assert fake.auto_focus
    cam.auto_focus(False)
    rig.run(0.1)
    assert not fake.auto_focus
    cam.focus_near(7)
    rig.run(0.5)
    cam.focus_stop()
    rig.run(0.1)
    held = fake.focus.pos
    assert 0x1000 < held < 0x8400
    rig.run(0.5)
    assert fake.focus.pos == held  # stopped
    cam.focus_to(0.5)
    rig.run(2.0)
    assert fake.focus.pos == pytest.approx(0x1000 + 0.5 * (0x8400 - 0x1000), abs=1)
    cam.focus_far()
    rig.run(8.0)
    assert fake.focus.pos == 0x1000  # the far end
    cam.focus_one_push()
    rig.run(0.1)
    assert fake.one_push_focus == 1
    cam.auto_focus(True)
    rig.run(0.1)
    assert fake.auto_focus
    assert "bad command" not in rig.names()


def test_manual_focus_under_auto_focus_is_refused_and_reported(rig):
    rig.cam.focus_to(0.3)  # auto focus is on: the camera answers "not executable" (sheet 8)
    with pytest.raises(DeviceError, match="Focus direct"):
        rig.run(1.0)
    assert rig.camera.focus.pos == 0x1000


def test_limits_keep_the_head_inside_and_clear_restores_the_range(rig):
    cam, fake = rig.cam, rig.camera
    cam.set_pan_tilt_limits(math.radians(-10), math.radians(20), math.radians(-5), math.radians(5))
    rig.run(0.2)
    assert fake.limit_up_right == (144, 72) and fake.limit_down_left == (-288, -72)  # VISCA +pan = right
    cam.move_to(math.radians(60), math.radians(20))
    rig.run(1.5)
    st = cam.position()
    assert st.pan == pytest.approx(math.radians(20), abs=math.radians(0.1))
    assert st.tilt == pytest.approx(math.radians(5), abs=math.radians(0.1))
    cam.clear_pan_tilt_limits()
    rig.run(0.2)
    assert fake.limit_up_right is None and fake.limit_down_left is None
    cam.move_to(math.radians(60), math.radians(20))
    rig.run(1.5)
    assert cam.position().pan == pytest.approx(math.radians(60), abs=math.radians(0.1))
    with pytest.raises(ValueError):
        cam.set_pan_tilt_limits(0.2, 0.1, 0.0, 0.1)


@given(st.booleans(), st.integers(-32768, 32767), st.integers(-32768, 32767))
def test_limit_set_packet_layout(up_right, pan, tilt):
    p = codec.pan_tilt_limit_set(1, up_right, pan, tilt)
    assert p[:6] == bytes((0x81, 0x01, 0x06, 0x07, 0x00, 1 if up_right else 0)) and p[-1] == 0xFF
    assert codec.from_nibbles(p[6:10]) == pan and codec.from_nibbles(p[10:14]) == tilt
    assert 0xFF not in p[:-1]
    clear = codec.pan_tilt_limit_clear(1, up_right)
    assert clear[4] == 0x01 and clear[6:14] == bytes.fromhex("070F0F0F070F0F0F")


@given(st.integers(0, 0xFFFF), st.one_of(st.none(), st.integers(0, 7)))
def test_focus_packets(position, speed):
    assert codec.from_nibbles(codec.focus_direct(1, position)[4:8], signed=False) == position
    far, near = codec.focus_far(1, speed), codec.focus_near(1, speed)
    assert far[:4] == near[:4] == bytes((0x81, 0x01, 0x04, 0x08))
    assert (far[4], near[4]) == ((2, 3) if speed is None else (0x20 | speed, 0x30 | speed))
