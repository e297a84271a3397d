"""One camera agent (sans-I/O): frames and messages in, messages out. No central process anywhere.

Per frame it detects robots (vision.markers), publishes each sighting,
learns its neighbourhood from the sightings it shares or not with the
others (network.neighbourhood), watches for people waving (network.calls),
and guides the robots it sees along their routes. Route planning is the
seed's back-propagation (section 5.2): a camera that sees a robot that
accepted a call sends a probe to its neighbours; each adds itself and
passes it on to its own neighbours not yet on it; the caller collects the
probes for `collect` seconds and announces the shortest route.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from network.calls import WaveDetector
from network.messages import Answer, Call, Guidance, Probe, Request, Route, Sighting
from network.neighbourhood import NeighbourhoodConfig, NeighbourhoodMap
from network.view_change import ViewChange
from vision.markers.detector import MarkerDetector, RobotSighting
from vision.markers.model import MarkerModel

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AgentConfig:
    name: str
    width: int = 640
    height: int = 480
    persistence: int = 10  # frames (seed: 10 at 15 fps)
    neighbourhood: NeighbourhoodConfig = field(default_factory=NeighbourhoodConfig)
    lag: float = 0.4  # s: own sightings are judged this late, once the others' reports are in
    collect: float = 1.0  # s a caller waits for route probes
    guide_period: float = 0.5  # s between guidance messages to one robot
    arrive_px: float = 120.0  # the caller's camera says "arrived" this close to the call (px; ~2 m here, the seed's circle)
    wave_time: float = 5.0  # s of waving in one place that make a call (a robot crossing a cell takes ~4 s)
    call_cooldown: float = 20.0  # s before the same camera calls again
    seen_recently: float = 1.0  # s: a robot counts as seen by this camera for route probes


class CameraAgent:
    def __init__(self, cfg: AgentConfig, markers: list[MarkerModel], peers: list[str] | None = None) -> None:
        self.cfg = cfg
        self.name = cfg.name
        self.detector = MarkerDetector(markers, cfg.width, cfg.height, persistence=cfg.persistence)
        self.nmap = NeighbourhoodMap(cfg.width, cfg.height, cfg.neighbourhood)
        for p in peers or ():
            if p != self.name:
                self.nmap.know(p)
        self.waves = WaveDetector(cfg.width, cfg.height, cfg.neighbourhood.cell, cfg.wave_time)
        self.view = ViewChange()
        self.forgotten: list[float] = []  # when this camera found its view changed and forgot its cells
        self.pending: list[tuple[float, str, tuple[int, int]]] = []
        self.remote: dict[tuple[str, str], list[float]] = {}
        self.latest: dict[str, tuple[float, RobotSighting]] = {}
        self.routes: dict[str, Route] = {}  # robot -> the route it told us it follows
        self.calls: dict[str, dict] = {}  # my calls
        self.forwarded: dict[tuple[str, str], int] = {}
        self.last_guide: dict[str, float] = {}
        self.last_call = -math.inf
        self.seq = 0

    # -- frames --------------------------------------------------------------------------
    def on_frame(self, bgr: np.ndarray, t: float) -> list:
        out: list = []
        if self.view.step(bgr):
            self._forget(t)
        for s in self.detector.process(bgr, t):
            cell = self.nmap.cell_of(s.u, s.v)
            self.latest[s.robot] = (t, s)
            self.pending.append((t, s.robot, cell))
            self.waves.robot_at(cell, t)
            out.append(Sighting(self.name, t, s.robot, s.u, s.v, cell, s.heading, s.front_known))
            out.extend(self._guide(s, t))
        for cell in self.waves.step(bgr, t):
            if t - self.last_call >= self.cfg.call_cooldown:
                u, v = self.nmap.cell_centre(cell)
                out.append(self._call(u, v, t))
        out.extend(self.tick(t))
        return out

    def _forget(self, t: float) -> None:
        """The view changed (the camera was moved): its cells see other floor, so what they learnt is void.

        Every other camera goes back to the prior and is learnt again from
        the sightings to come; the other cameras unlearn this one's old view
        from the sightings it no longer shares, as for any change."""
        peers = list(self.nmap.logodds)
        self.nmap = NeighbourhoodMap(self.cfg.width, self.cfg.height, self.cfg.neighbourhood)
        for p in peers:
            self.nmap.know(p)
        self.pending.clear()  # sightings in the old view's cells
        self.forgotten.append(t)
        log.warning("%s: the view changed at %.1f s (camera moved?): relearning its neighbourhood", self.name, t)

    def tick(self, t: float) -> list:
        """Timers: judge old sightings for the neighbourhood, close calls whose collection time is up."""
        keep = []
        for (ts, robot, cell) in self.pending:
            if t - ts < self.cfg.lag:
                keep.append((ts, robot, cell))
                continue
            for other in list(self.nmap.logodds):
                times = self.remote.get((other, robot), ())
                shared = any(abs(x - ts) <= self.cfg.neighbourhood.window for x in times)
                self.nmap.update(other, cell, shared)
        self.pending = keep
        for key, times in self.remote.items():
            self.remote[key] = [x for x in times if t - x < 5.0]
        out = []
        for call_id, c in self.calls.items():
            if not c["done"] and t >= c["deadline"]:
                c["done"] = True
                if c["candidates"]:
                    path, robot = min(c["candidates"], key=lambda pr: (len(pr[0]), pr[1]))
                    out.append(Route(self.name, t, call_id, robot, path, c["u"], c["v"]))
                    log.info("%s: call %s -> %s via %s", self.name, call_id, robot, "-".join(path))
                else:
                    log.info("%s: call %s found no free robot", self.name, call_id)
        return out

    def _call(self, u: float, v: float, t: float) -> Call:
        self.seq += 1
        self.last_call = t
        call_id = f"{self.name}-{self.seq}"
        self.calls[call_id] = {"u": u, "v": v, "deadline": t + self.cfg.collect, "candidates": [], "done": False}
        return Call(self.name, t, call_id, self.name, u, v)

    def _guide(self, s: RobotSighting, t: float) -> list:
        route = self.routes.get(s.robot)
        if route is None:
            return []
        if self.name not in route.path and route.path[0] not in self.nmap.neighbours():
            return []
        if t - self.last_guide.get(s.robot, -math.inf) < self.cfg.guide_period:
            return []
        self.last_guide[s.robot] = t
        arrived = False
        if self.name not in route.path:
            # The robot left the first camera's view before it set off: lead it back there (leg -1).
            leg = -1
            target = self.nmap.region_centre(route.path[0])
        elif (leg := route.path.index(self.name)) == len(route.path) - 1:
            target = (route.u, route.v)
            arrived = math.hypot(target[0] - s.u, target[1] - s.v) <= self.cfg.arrive_px
        else:
            target = self.nmap.region_centre(route.path[leg + 1])
            if target is None:
                return []
        dx, dy = target[0] - s.u, target[1] - s.v
        ux, uy = math.cos(s.heading), math.sin(s.heading)
        # Left of the robot seen from above in an image whose y points down: (uy, -ux).
        bearing = math.atan2(dx * uy - dy * ux, dx * ux + dy * uy)
        return [Guidance(self.name, t, s.robot, route.call_id, leg, bearing, arrived)]

    # -- messages ------------------------------------------------------------------------
    def on_message(self, msg, t: float) -> list:
        if msg.sender == self.name:
            return []
        if isinstance(msg, Sighting):
            self.nmap.know(msg.sender)
            self.remote.setdefault((msg.sender, msg.robot), []).append(msg.t)
            return []
        if isinstance(msg, Request):
            if msg.camera == self.name:
                return [self._call(msg.u, msg.v, t)]
            return []
        if isinstance(msg, Answer):
            if not msg.accept:
                return []
            seen = self.latest.get(msg.robot)
            if seen is None or t - seen[0] > self.cfg.seen_recently:
                return []
            return self._probe(msg.call_id, msg.robot, (), t)
        if isinstance(msg, Probe):
            if msg.to != self.name:
                return []
            return self._probe(msg.call_id, msg.robot, msg.path, t)
        if isinstance(msg, Route):
            if msg.sender == msg.robot:  # the robot telling which route it follows
                self.routes[msg.robot] = msg
            return []
        if isinstance(msg, Guidance):
            if msg.arrived:
                self.routes.pop(msg.robot, None)
            return []
        return []

    def _probe(self, call_id: str, robot: str, path: tuple[str, ...], t: float) -> list:
        if self.name in path:
            return []
        path = path + (self.name,)
        mine = self.calls.get(call_id)
        if mine is not None:
            if not mine["done"]:
                mine["candidates"].append((path, robot))
            return []
        key = (call_id, robot)
        if self.forwarded.get(key, 1 << 30) <= len(path):
            return []
        self.forwarded[key] = len(path)
        return [Probe(self.name, t, call_id, robot, path, n) for n in self.nmap.neighbours() if n not in path]
