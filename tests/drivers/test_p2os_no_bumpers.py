"""A Pioneer that reports no bumper ring (CONFIG FrontBumps = RearBumps = 0, as AMRISim's p3dx) has no bumpers
in its BaseState, and a collision shows as its motor stall bits (issue 10)."""

from __future__ import annotations

from fakes.p2os.firmware import FakeP2OSConfig
from p2os_rig import Rig
from test_p2os_driver import WallWorld


def test_bumper_count_zero_is_honoured_and_the_stall_reaches_base_state() -> None:
    with Rig(world=WallWorld(1.0), fake=FakeP2OSConfig(front_bumps=0, rear_bumps=0)) as rig:
        rig.driver.open()
        rig.run(0.5)
        assert rig.driver.state().bumpers == ()  # not ten phantom bumpers
        stalled = []
        rig.run(5.0, each=lambda: (rig.driver.drive(0.3, 0.0), stalled.append(rig.driver.state().stalled)))
        st = rig.driver.state()
        assert st.bumpers == () and not st.bumped
        assert st.stalled == (True, True)  # both wheels: pushing the wall
        assert not any(any(s) for s in stalled[:20])  # not while it was still free


def test_a_fitted_ring_still_shows_its_segments() -> None:
    with Rig(fake=FakeP2OSConfig(front_bumps=5, rear_bumps=3)) as rig:
        rig.driver.open()
        rig.run(0.5)
        assert len(rig.driver.state().bumpers) == 8
