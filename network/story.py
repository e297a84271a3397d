"""The issue's acceptance story, step by step, on the in-process network: learn, call, kill, call again.

Shared by the test (which asserts) and the benchmark (which reports): each
step runs simulated time until its goal is met or its limit passes, and
returns what happened and when.
"""

from __future__ import annotations

from collections import deque

from network.messages import Guidance
from network.sim import NetworkSim


def hops(graph: set[frozenset[str]], start: str, goal: str) -> list[str] | None:
    """Shortest camera path in an undirected graph (breadth first), or None."""
    prev = {start: None}
    q = deque([start])
    while q:
        n = q.popleft()
        if n == goal:
            path = []
            while n is not None:
                path.append(n)
                n = prev[n]
            return path[::-1]
        for e in graph:
            if n in e:
                (m,) = e - {n}
                if m not in prev:
                    prev[m] = n
                    q.append(m)
    return None


def learn(sim: NetworkSim, limit: float = 120.0, every: float = 2.0) -> dict:
    """Run until the learnt graph equals the true one (over the live cameras); when, and the curve."""
    truth = sim.true_graph()
    start = sim.world.t
    curve = []
    while sim.world.t - start < limit:
        sim.run(every)
        g = sim.learnt_graph()
        curve.append((round(sim.world.t - start, 1), len(g & truth) / max(1, len(truth)), len(g - truth)))
        if g == truth:
            return {"learnt_at": sim.world.t - start, "curve": curve, "graph": g, "truth": truth}
    return {"learnt_at": None, "curve": curve, "graph": sim.learnt_graph(), "truth": truth}


def call(sim: NetworkSim, camera: str, u: float, v: float, limit: float = 120.0, arrive: bool = True) -> dict:
    """Request a robot at a camera's pixel; follow the route to arrival (or only until it is planned).

    Returns the route, the cameras whose guidance the robot took in order, the time taken, and
    which cameras saw which robot and which robots were busy when the call went out."""
    guides: list[tuple[str, str]] = []
    orig = sim.bus.publish

    def spy(sender, msg, key=None):
        if isinstance(msg, Guidance):
            guides.append((msg.robot, msg.sender))
        return orig(sender, msg, key)

    sim.bus.publish = spy
    before = len(sim.routes)
    seen_at_call = {r: sorted(c for c, a in sim.agents.items() if sim.world.camera_alive(c)
                              and r in a.latest and sim.world.t - a.latest[r][0] < 1.0) for r in sim.robots}
    busy_at_call = {r: ra.busy for r, ra in sim.robots.items()}
    sim.request(camera, u, v)
    start = sim.world.t
    route = None
    try:
        while sim.world.t - start < limit:
            sim.step()
            if route is None and len(sim.routes) > before:
                route = sim.routes[before]
                if not arrive:
                    break
            if route is not None and route.call_id in sim.robots[route.robot].arrived_calls:
                break
    finally:
        sim.bus.publish = orig
    arrived = route is not None and route.call_id in sim.robots[route.robot].arrived_calls
    order: list[str] = []
    if route is not None:
        leg = -1
        for robot, cam in guides:  # the guidance the robot takes: never from a camera behind it
            if robot != route.robot:
                continue
            k = route.path.index(cam) if cam in route.path else -1
            if k >= leg and (not order or order[-1] != cam):
                order.append(cam)
                leg = k
    return {"route": route, "arrived": arrived, "time": sim.world.t - start, "guided_by": order,
            "seen_at_call": seen_at_call, "busy_at_call": busy_at_call}


def kill(sim: NetworkSim, camera: str, limit: float = 90.0, every: float = 1.0) -> dict:
    """Kill a camera; run until no live camera keeps a link to it. When."""
    sim.world.kill(camera)
    start = sim.world.t
    while sim.world.t - start < limit:
        sim.run(every)
        if not any(camera in a.nmap.neighbours() for c, a in sim.agents.items() if sim.world.camera_alive(c)):
            return {"unlearnt_at": sim.world.t - start}
    return {"unlearnt_at": None}
