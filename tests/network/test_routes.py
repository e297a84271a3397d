"""Distributed route planning on agents whose neighbourhoods are given: shortest route, busy robots decline."""

from __future__ import annotations

import pytest

from network.agent import AgentConfig, CameraAgent
from network.bus import InProcessBus
from network.messages import Request
from network.robot_agent import RobotAgent
from vision.markers.detector import RobotSighting
from vision.markers.model import MarkerModel

MARKERS = [MarkerModel("r1", (("R", "R"), ("B", "B"))), MarkerModel("r2", (("B", "R"), ("R", "R")))]
RING = [("A", "B"), ("B", "C"), ("C", "D"), ("D", "A"), ("C", "E")]


def network(edges, key=None):
    names = sorted({n for e in edges for n in e})
    bus = InProcessBus()
    agents = {n: CameraAgent(AgentConfig(n, collect=0.5), MARKERS, peers=names) for n in names}
    for a, b in edges:
        for x, y in ((a, b), (b, a)):
            for _ in range(5):
                agents[x].nmap.update(y, (1, 1), True)
    for n, ag in agents.items():
        bus.join(n, (lambda ag_: lambda m: ag_.on_message(m, 0.0))(ag), key)
    robots = {r: RobotAgent(r) for r in ("r1", "r2")}
    for r, ra in robots.items():
        bus.join("robot/" + r, (lambda ra_: lambda m: ra_.on_message(m, 0.0))(ra), key)
    return bus, agents, robots


def see(agent, robot, t=0.0):
    agent.latest[robot] = (t, RobotSighting(robot, 100, 100, 0.0, True, 4, 1.0, 1.0, frozenset()))


def call(bus, agents, camera):
    bus.publish("operator", Request("operator", 0.0, camera, 300.0, 200.0))
    bus.flush()
    out = agents[camera].tick(1.0)
    for m in out:
        bus.publish(camera, m)
    bus.flush()
    return out


def test_the_nearest_free_robot_takes_the_shortest_route():
    bus, agents, robots = network(RING)
    see(agents["A"], "r1")
    see(agents["E"], "r2")
    (route,) = call(bus, agents, "D")
    assert (route.robot, route.path) == ("r1", ("A", "D"))  # r2 would need E-C-D
    assert robots["r1"].busy and not robots["r2"].busy
    assert agents["B"].routes["r1"].path == ("A", "D")  # the robot told every camera its route


def test_a_busy_robot_declines_and_the_route_goes_around_a_missing_link():
    edges = [e for e in RING if "B" not in e]  # B is dead: its links unlearnt
    bus, agents, robots = network(edges + [("B", "X")])
    see(agents["A"], "r1")
    see(agents["E"], "r2")
    robots["r2"].route = object()  # busy serving another call
    (route,) = call(bus, agents, "C")
    assert (route.robot, route.path) == ("r1", ("A", "D", "C"))
    assert not any(agents["B"].forwarded)  # no probe reached the camera with no link


def test_no_route_without_a_path_of_neighbours():
    bus, agents, robots = network([("A", "B"), ("C", "D")])
    see(agents["A"], "r1")
    assert call(bus, agents, "D") == []
    assert not robots["r1"].busy


def test_guidance_stamped_by_another_clock_is_read_against_the_heading_at_receipt():
    """A camera on another computer stamps its frames with its own clock: a time outside the robot's odometry
    history must not pick the oldest heading it remembers (that would point the goal anywhere)."""
    from network.messages import Guidance, Route
    ra = RobotAgent("r1")
    ra.on_message(Route("C", 0.0, "C-1", "r1", ("C",), 1.0, 1.0), 0.0)
    for k in range(50):  # turning at 0.5 rad/s for 5 s
        ra.odometry(100.0 + 0.1 * k, 0.05 * k)
    ra.on_message(Guidance("C", 104.0, "r1", "C-1", 0, 0.3), 104.9)  # same clock: the heading at 104 s
    assert ra.goal(104.9) == pytest.approx(0.05 * 40 + 0.3)
    ra.on_message(Guidance("C", 1.7e9, "r1", "C-1", 0, 0.3), 104.9)  # wall-clock stamp: the newest heading
    assert ra.goal(104.9) == pytest.approx(0.05 * 49 + 0.3)
    ra.on_message(Guidance("C", 3.0, "r1", "C-1", 0, 0.3), 104.9)  # a clock far behind: the newest too
    assert ra.goal(104.9) == pytest.approx(0.05 * 49 + 0.3)
