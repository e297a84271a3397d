"""The in-process bus: probes go to their addressee only; partitions and dead peers cut messages."""

from __future__ import annotations

from network.bus import InProcessBus
from network.messages import Probe, Sighting


def test_probes_reach_only_their_addressee_and_partitions_cut_both_ways():
    cut = {"on": False}
    bus = InProcessBus(lambda a, b: cut["on"] and ("E" in (a, b)) and a != b)
    heard = {n: [] for n in "ABE"}
    for n in heard:
        bus.join(n, (lambda n_: lambda m: heard[n_].append(m))(n))
    bus.publish("A", Probe("A", 0.0, "c", "r1", ("A",), "B"))
    bus.publish("A", Sighting("A", 0.0, "r1", 1.0, 2.0, (0, 0), 0.0, True))
    bus.flush()
    assert [type(m).__name__ for m in heard["B"]] == ["Probe", "Sighting"]
    assert [type(m).__name__ for m in heard["E"]] == ["Sighting"]
    cut["on"] = True
    bus.publish("A", Sighting("A", 1.0, "r1", 1.0, 2.0, (0, 0), 0.0, True))
    bus.publish("E", Sighting("E", 1.0, "r2", 1.0, 2.0, (0, 0), 0.0, True))
    bus.flush()
    assert len(heard["E"]) == 1 and len(heard["B"]) == 3 and len(heard["A"]) == 0
    bus.down.add("B")
    bus.publish("A", Sighting("A", 2.0, "r1", 1.0, 2.0, (0, 0), 0.0, True))
    bus.flush()
    assert len(heard["B"]) == 3
