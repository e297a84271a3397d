"""The issue's done-when on the simulated building (five cameras, two robots), in one process.

MCC >= 0.9 on every camera; the learnt graph equals the true overlap graph
within two minutes of robots moving; a call reached by the nearest free
robot through the right cameras; after a camera is killed its links go and
routes go around it (a busy robot declining on the way).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.network_metrics import metrics
from fakes.building.spec import load_building
from network import story
from network.sim import NetworkSim

WORLD = Path(__file__).resolve().parents[2] / "worlds" / "network" / "building.yaml"


@pytest.mark.slow
def test_learn_call_kill_and_go_around():
    sim = NetworkSim(load_building(WORLD, ["people.1.wave_from=1000"]), key=b"test-network")
    learnt = story.learn(sim, limit=120.0)
    assert learnt["learnt_at"] is not None and learnt["learnt_at"] <= 120.0, learnt["curve"]
    truth = learnt["truth"]
    assert truth == {frozenset(e) for e in ("AB", "BC", "CD", "DA", "CE")}

    first = story.call(sim, "C", 320, 240, limit=120.0)
    route = first["route"]
    assert first["arrived"], first
    shortest = min(len(story.hops(truth, cam, "C")) for r in sim.robots for cam in first["seen_at_call"][r])
    assert len(route.path) == shortest and route.path[-1] == "C"
    assert all(frozenset(p) in truth for p in zip(route.path, route.path[1:]))
    assert [c for c in first["guided_by"] if c in route.path] == list(route.path)

    gone = story.kill(sim, "B", limit=120.0)
    assert gone["unlearnt_at"] is not None
    assert not any("B" in e for e in sim.learnt_graph())

    busy = story.call(sim, "E", 320, 240, arrive=False)
    assert busy["route"] is not None
    around = story.call(sim, "C", 320, 240, limit=150.0)
    r = around["route"]
    assert r.robot != busy["route"].robot  # the busy robot declined
    assert "B" not in r.path and all(frozenset(p) in sim.true_graph() for p in zip(r.path, r.path[1:]))
    assert around["arrived"], around

    for cam, counts in sim.counts.items():
        assert metrics(counts.c)["MCC"] >= 0.9, (cam, counts.c)
