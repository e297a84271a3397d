"""The VISCA driver against the fake camera over a real pseudo-terminal, in lockstep on a SimClock."""

from __future__ import annotations

import math

import pytest

from visca_rig import Rig


@pytest.fixture
def rig():
    r = Rig()
    r.cam.open()
    yield r
    r.close()


def test_open_sets_address_clears_and_reads_identity(rig):
    assert rig.names()[:3] == ["AddressSet", "IF_Clear broadcast", "inquiry 09 00 02"]
    assert rig.camera.address == 1
    info = rig.cam.info
    assert info.model == "EVI-D100" and info.details["model_id"] == 0x040D and info.details["sockets"] == 2
    st = rig.cam.position()
    assert st.timestamp > 0 and st.pan == 0.0 and st.tilt == 0.0 and not st.moving


def test_absolute_move_takes_the_time_the_speed_table_says(rig):
    # 45 deg pan left at 50% of 300 deg/s: nearest D100 step is 155 deg/s (sheet 7) -> about 0.29 s
    rig.cam.move_to(math.radians(45), math.radians(-10), speed=0.5)
    rig.run(0.2)
    mid = rig.cam.position()  # answers are at most poll_interval (0.1 s) old
    assert mid.moving and 0.1 < mid.pan < math.radians(45)
    assert rig.camera.pan.pos < 0  # REP-103 +pan (left) is VISCA -pan (right is +, sheet 6)
    rig.run(0.3)
    st = rig.cam.position()
    assert st.pan == pytest.approx(math.radians(45), abs=math.radians(0.1))
    assert st.tilt == pytest.approx(math.radians(-10), abs=math.radians(0.1))
    assert not st.moving and not rig.world.head.moving
    assert rig.world.head.pan == pytest.approx(st.pan, abs=1e-3)
    assert rig.camera.sockets == {1: None, 2: None}


def test_relative_move_and_home(rig):
    rig.cam.move_to(math.radians(10), 0.0)
    rig.run(0.3)
    rig.cam.move_by(math.radians(5), math.radians(5))
    rig.run(0.3)
    assert "RelativePosition" in rig.names()
    st = rig.cam.position()
    assert st.pan == pytest.approx(math.radians(15), abs=1e-3) and st.tilt == pytest.approx(math.radians(5), abs=1e-3)
    rig.cam.home()
    rig.run(0.3)
    assert "Home" in rig.names()
    assert abs(rig.cam.position().pan) < 1e-3 and abs(rig.cam.position().tilt) < 1e-3


def test_rate_drive_moves_at_the_nearest_step_and_stops(rig):
    rig.cam.move_rate(math.radians(-27.0), 0.0)  # pan right at 27 deg/s = D100 step 0D
    rig.run(0.5)
    a = rig.cam.position()
    rig.run(0.5)
    b = rig.cam.position()
    assert b.moving
    rate = (b.pan - a.pan) / (b.timestamp - a.timestamp)
    assert rate == pytest.approx(math.radians(-27.0), rel=0.05)
    rig.cam.stop()
    rig.run(0.3)
    c = rig.cam.position()
    rig.run(0.3)
    assert rig.cam.position().pan == pytest.approx(c.pan, abs=1e-6) and not rig.cam.position().moving


def test_repeated_identical_rate_commands_are_not_resent_while_pending(rig):
    for _ in range(5):
        rig.cam.move_rate(0.3, 0.1)
    rig.run(0.05)
    assert rig.names().count("PanTiltDrive") == 1


def test_rate_drive_stops_at_the_mechanical_end(rig):
    rig.cam.move_rate(10.0, 0.0)  # beyond the top speed: clipped to 300 deg/s
    rig.run(1.5)
    assert rig.cam.position().pan == pytest.approx(rig.cam.limits.pan_max, abs=1e-3)


def test_zoom_direct_and_variable(rig):
    rig.cam.zoom_to(0.5)
    rig.run(2.0)
    assert rig.cam.position().zoom == pytest.approx(0.5, abs=0.01)
    rig.cam.zoom_rate(-1.0)
    rig.run(0.2)
    assert rig.cam.position().zoom < 0.5
    rig.cam.zoom_rate(0.0)
    rig.run(0.6)
    z = rig.cam.position().zoom
    rig.run(0.6)
    assert rig.cam.position().zoom == pytest.approx(z, abs=1e-6)
    assert rig.world.head.zoom == pytest.approx(z, abs=1e-3)


def test_out_of_range_move_is_clipped_and_logged(rig, caplog):
    rig.cam.move_to(4.0, -2.0)
    assert "outside the EVI-D100 range" in caplog.text
    rig.run(1.0)
    st, lim = rig.cam.position(), rig.cam.limits
    assert st.pan == pytest.approx(lim.pan_max, abs=1e-3) and st.tilt == pytest.approx(lim.tilt_min, abs=1e-3)


def test_never_a_third_command_while_two_execute(rig):
    rig.cam.move_to(math.radians(90), 0.0, speed=0.01)  # slow: holds socket 1 for seconds
    rig.run(0.05)
    rig.cam.zoom_to(1.0)  # holds socket 2
    rig.run(0.05)
    assert all(rig.camera.sockets.values())
    rig.cam.move_to(math.radians(-20), 0.0)  # a third: the driver cancels the superseded move first
    rig.run(0.6)
    assert "Cancel 1" in rig.names()
    assert rig.camera.buffer_full_sent == 0
    assert rig.cam.position().pan == pytest.approx(math.radians(-20), abs=1e-3)


def test_garbage_on_the_wire_is_skipped(rig):
    rig.pair.write(bytes.fromhex("00 13 37 90 77 FF 42"))
    rig.cam.move_to(math.radians(20), 0.0)
    rig.run(0.4)
    assert rig.cam.position().pan == pytest.approx(math.radians(20), abs=1e-3)


def test_network_change_redoes_address_set(rig):
    rig.pair.write(bytes.fromhex("90 38 FF"))
    rig.run(0.1)
    assert rig.names().count("AddressSet") == 2


def test_close_clears_and_stops():
    r = Rig()
    r.cam.open()
    r.cam.move_rate(0.5, 0.0)
    r.run(0.2)
    r.close()
    assert r.names()[-3:] == ["IF_Clear", "PanTiltDrive", "Zoom stop"]
    assert not r.camera.pan.moving
    r.cam.close()  # idempotent
    with pytest.raises(Exception, match="after close"):
        r.cam.move_to(0.0, 0.0)


def test_an_evi_d31_is_named_as_configured_not_as_its_d30_twin(caplog):
    """The D31 answers with the D30's model id; `robot check` said "configured model: EVI-D30" for a D31 config."""
    r = Rig(model="EVI-D31")
    try:
        r.cam.open()
        info = r.cam.info
        assert info.details["configured_model"] == "EVI-D31" and info.model == "EVI-D31"
        assert info.details["model_id"] == 0x0402
        assert "says it is" not in caplog.text  # the id is the D31's own: no mismatch warning
    finally:
        r.close()


def test_each_model_moves_in_its_own_units():
    for model, deg in (("EVI-D30", 45.0), ("EVI-D70", 150.0)):
        r = Rig(model=model, options=None)
        try:
            r.cam.open()
            r.cam.move_to(math.radians(-deg), 0.0)
            r.run(3.0)
            m = r.camera.model
            assert r.camera.pan.pos == pytest.approx(deg * m.pan_per_deg, abs=1)
            assert r.cam.position().pan == pytest.approx(math.radians(-deg), abs=math.radians(0.2))
        finally:
            r.close()


def test_same_absolute_target_each_tick_is_sent_once(rig):
    for _ in range(10):  # the control loop re-asks for the same target every tick
        rig.cam.move_to(math.radians(60), 0.0, speed=0.2)
        rig.run(0.02)
    assert rig.names().count("AbsolutePosition") == 1
    rig.run(1.0)
    assert rig.cam.position().pan == pytest.approx(math.radians(60), abs=1e-3)


def test_zero_rate_every_tick_sends_one_stop(rig):
    rig.cam.move_rate(0.4, 0.0)
    rig.run(0.1)
    for _ in range(10):
        rig.cam.move_rate(0.0, 0.0)
        rig.run(0.02)
    drives = [r.packet for r in rig.camera.received if r.name == "PanTiltDrive"]
    assert len(drives) == 2 and drives[-1][6:8] == bytes.fromhex("03 03")
