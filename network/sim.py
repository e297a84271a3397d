"""The whole network in one process over the simulated building: the tests' and the benchmark's harness.

Each step of simulated time: the building moves; every live camera renders
its frame, and its agent turns it into messages; the robots' agents answer;
the in-process bus delivers everything (replies included) before the next
step; robots with a route drive by the `navigate` behaviour with rangers
cast in the building. Dead cameras are off the bus; partitions cut it.
Ground truth is kept beside what each camera decided, for the benchmark.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from fakes.building.render import CameraView
from fakes.building.spec import BuildingSpec
from fakes.building.world import BuildingWorld, _along
from network.agent import AgentConfig, CameraAgent
from network.bus import InProcessBus
from network.fleet import Fleet
from network.messages import Route
from network.neighbourhood import NeighbourhoodConfig
from network.robot_agent import RobotAgent
from vision.markers.detector import MarkerDetector
from vision.markers.model import MarkerModel

CLASSES = ("TP", "TN", "FP_RS", "FP_NRS", "FN")


def markers_of(spec: BuildingSpec) -> list[MarkerModel]:
    return [MarkerModel(r.name, tuple(tuple(row) for row in r.rows), r.strip_length, r.strip_width, 0.8,
                        r.marker_height) for r in spec.robots]


@dataclass
class Counts:
    c: dict[str, int] = field(default_factory=lambda: {k: 0 for k in CLASSES})

    def add(self, k: str) -> None:
        self.c[k] += 1


class NetworkSim:
    def __init__(self, spec: BuildingSpec, fps: float = 10.0, persistence: int = 10, key: bytes | None = None,
                 shadow_persistence: int | None = None, neighbourhood: NeighbourhoodConfig | None = None) -> None:
        self.spec, self.dt = spec, 1.0 / fps
        self.world = BuildingWorld(spec)
        self.markers = markers_of(spec)
        self.views = {c.name: CameraView(spec, c) for c in spec.cameras}
        self.bus = InProcessBus(self.world.partitioned)
        names = [c.name for c in spec.cameras]
        self.agents: dict[str, CameraAgent] = {}
        for c in spec.cameras:
            cfg = AgentConfig(c.name, c.width, c.height, persistence,
                              neighbourhood or NeighbourhoodConfig())
            a = CameraAgent(cfg, self.markers, peers=names)
            self.agents[c.name] = a
            self.bus.join(c.name, (lambda a_: (lambda m: a_.on_message(m, self.world.t)))(a), key)
        self.robots = {r.name: RobotAgent(r.name) for r in spec.robots}
        for name, ra in self.robots.items():
            self.bus.join("robot/" + name, (lambda r_: (lambda m: r_.on_message(m, self.world.t)))(ra), key)
        self.fleet = Fleet(self.world, self.robots)
        self.shadow = {c.name: MarkerDetector(self.markers, c.width, c.height, persistence=shadow_persistence)
                       for c in spec.cameras} if shadow_persistence is not None else {}
        self.counts = {n: Counts() for n in names}
        self.shadow_counts = {n: Counts() for n in names}
        self.detect_time = 0.0
        self.frames = 0
        self.routes: list[Route] = []
        self.key = key

    # -- truth -------------------------------------------------------------------------
    def truth(self, cam: str, robot: str, x: float, y: float, th: float) -> tuple[str, tuple[float, float] | None]:
        """'in' (whole marker in view, with its centre pixel), 'out' (none of it), or 'partial'."""
        view = self.views[cam]
        rs = view.robots[robot]
        pts = view.strip_centres(rs, x, y, th)
        inside = [view.visible(px, py, rs.marker_height, margin=6) for _, px, py in pts]
        # "out" only when no strip reaches into the frame at all (a strip's centre may lie past the edge
        # while half of it shows): a half strip a camera sees is neither a hit nor a miss.
        reach = -0.5 * self._px_per_strip(cam)
        touching = [view.visible(px, py, rs.marker_height, margin=reach) for _, px, py in pts]
        if all(inside):
            import numpy as np
            uv = view.project(np.array([[x, y, rs.marker_height]]))
            return "in", (float(uv[0, 0]), float(uv[0, 1]))
        return ("out" if not any(touching) else "partial"), None

    def _score(self, counts: Counts, cam: str, sightings) -> None:
        by = {s.robot: s for s in sightings}
        tol = 1.5 * max(self._px_per_strip(cam), 8.0)
        for name, body in self.world.robots.items():
            kind, uv = self.truth(cam, name, body.x, body.y, body.theta)
            s = by.get(name)
            if kind == "partial":
                continue
            if kind == "in":
                if s is None:
                    counts.add("FN")
                elif math.hypot(s.u - uv[0], s.v - uv[1]) <= tol:
                    counts.add("TP")
                else:
                    counts.add("FP_RS")
            else:
                counts.add("TN" if s is None else "FP_NRS")

    def _px_per_strip(self, cam: str) -> float:
        c = next(c for c in self.spec.cameras if c.name == cam)
        f = (c.width / 2.0) / math.tan(c.fov / 2.0)
        r = self.spec.robots[0]
        return f * r.strip_length / (c.z - r.marker_height)

    # -- running -------------------------------------------------------------------------
    def step(self) -> None:
        w = self.world
        self.fleet.drive()
        w.step(self.dt)
        state = w.state()
        for name, ra in self.robots.items():
            ra.odometry(w.t, w.robots[name].theta)
        for cam, agent in self.agents.items():
            if not w.camera_alive(cam):
                self.bus.down.add(cam)
                continue
            img = self.views[cam].render(state)
            t0 = time.perf_counter()
            out = agent.on_frame(img, w.t)
            self.detect_time += time.perf_counter() - t0
            self.frames += 1
            sightings = [(m) for m in out if type(m).__name__ == "Sighting"]
            self._score(self.counts[cam], cam, sightings)
            if self.shadow:
                self._score(self.shadow_counts[cam], cam, self.shadow[cam].process(img, w.t))
            for m in out:
                if isinstance(m, Route):
                    self.routes.append(m)
                self.bus.publish(cam, m)
        self.bus.flush()

    def run(self, seconds: float, until=None) -> float:
        end = self.world.t + seconds
        while self.world.t < end - 1e-9:
            self.step()
            if until is not None and until(self):
                break
        return self.world.t

    def request(self, camera: str, u: float, v: float) -> None:
        """A call published on the network (as an operator's or an app's request would be)."""
        from network.messages import Request
        self.bus.publish("operator", Request("operator", self.world.t, camera, u, v), key=self.key)
        self.bus.flush()

    # -- graphs ------------------------------------------------------------------------
    def learnt_graph(self) -> set[frozenset[str]]:
        edges = set()
        for cam, agent in self.agents.items():
            if not self.world.camera_alive(cam):
                continue
            for other in agent.nmap.neighbours():
                if self.world.camera_alive(other):
                    edges.add(frozenset((cam, other)))
                else:
                    edges.add(frozenset((cam, other)))  # a link to a dead camera still counts until unlearnt
        return edges

    def true_graph(self, alive_only: bool = True) -> set[frozenset[str]]:
        """Camera pairs that both see a marker's centre somewhere on the robots' patrol paths (walls hide it).

        The centre, not the whole marker: a camera finds a robot from two of its strips, so two views
        that share only the edge where half a marker shows in each do overlap for the network."""
        edges = set()
        cams = [c.name for c in self.spec.cameras if not alive_only or self.world.camera_alive(c.name)]
        for r in self.spec.robots:
            total = sum(math.dist(a, b) for a, b in zip(r.waypoints, r.waypoints[1:] + r.waypoints[:1]))
            s = 0.0
            while s < total:
                x, y, th = _along(r.waypoints, s)
                seen = [c for c in cams if self.views[c].visible(x, y, r.marker_height, margin=6)]
                for i, a in enumerate(seen):
                    for b in seen[i + 1:]:
                        edges.add(frozenset((a, b)))
                s += 0.1
        return edges
