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
