"""Faults in the simulated building: a partition unlearns the links across it, and they come back after."""

from __future__ import annotations

from pathlib import Path

import pytest

from fakes.building.spec import load_building
from network import story
from network.sim import NetworkSim

WORLD = Path(__file__).resolve().parents[2] / "worlds" / "network" / "building.yaml"


@pytest.mark.slow
def test_a_partition_cuts_the_links_across_it_and_they_are_relearnt_when_it_heals():
    spec = load_building(WORLD, ["people.1.wave_from=1000", "partitions=[{at: 70.0, until: 160.0, group: [E]}]"])
    sim = NetworkSim(spec)
    assert story.learn(sim, limit=70.0)["learnt_at"] is not None
    assert "E" in sim.agents["C"].nmap.neighbours()
    sim.run(160.0 - sim.world.t)
    assert sim.agents["C"].nmap.neighbours().count("E") == 0 and "C" not in sim.agents["E"].nmap.neighbours()
    assert frozenset("CE") in sim.true_graph()  # the views still overlap: only the network is cut
    healed = sim.world.t
    while "E" not in sim.agents["C"].nmap.neighbours() and sim.world.t - healed < 90.0:
        sim.run(2.0)
    assert "E" in sim.agents["C"].nmap.neighbours()


@pytest.mark.slow
def test_a_moved_camera_unlearns_the_links_of_its_old_view_and_learns_its_new_ones():
    """C, tilted 0.5 rad toward the east room (it overlaps B and E), is turned round at 80 s to look west
    (B and D). The link to E goes on both sides and the link to D is learnt; C itself notices that its
    view changed and forgets its cells at once (with no robot crossing the cells it shared with E in
    the new view, they would never have been unlearnt: 155 s after the turn C still listed E)."""
    spec = load_building(WORLD, ["people.1.wave_from=1000", "cameras.2.tilt=0.5", "cameras.2.moved_at=80.0",
                                 "cameras.2.move_yaw=3.14159"])
    sim = NetworkSim(spec)
    before = story.learn(sim, limit=80.0)
    assert before["learnt_at"] is not None
    assert before["truth"] == {frozenset(e) for e in ("AB", "AD", "BC", "CE")}
    assert sim.agents["C"].forgotten == []
    sim.run(80.05 - sim.world.t)  # the turn
    after = story.learn(sim, limit=120.0)
    assert after["truth"] == {frozenset(e) for e in ("AB", "AD", "BC", "CD")}
    assert after["learnt_at"] is not None, after["curve"]  # CE gone, CD learnt
    c = sim.agents["C"]
    assert len(c.forgotten) == 1 and 80.0 <= c.forgotten[0] <= 81.0  # within the 5 frames ViewChange waits
    assert "E" not in c.nmap.neighbours() and "C" not in sim.agents["E"].nmap.neighbours()
    assert "D" in c.nmap.neighbours()
    for cam, agent in sim.agents.items():  # no other camera thought its own view had changed
        assert cam == "C" or agent.forgotten == []
