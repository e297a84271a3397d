"""The network as separate processes over Zenoh: one per camera agent, and the simulated building's world.

`python -m network.process agent CONFIG --camera A` runs one camera agent;
`python -m network.process world CONFIG` runs the simulated building (the
robots, their agents and the rendering state the simulated cameras draw
from). In simulation the world steps in lockstep: it publishes the state of
step k, every live agent renders its view, handles its frame and what it
has heard, and acknowledges k; only then does the world step again, so a run
is bounded by the CPU, never by wall-clock sleeps. A camera killed by the
world file exits; a partition is real: the cameras of its group reopen
their Zenoh sessions where no camera outside it can reach them (with a
deployment's own Zenoh file it is emulated by dropping on receipt). Agents with a real camera
(V4L2, RTSP) run free on their own capture clock.
"""

from __future__ import annotations

import argparse
import json
import logging
import queue
import sys
import time
from pathlib import Path

from network.config import NetworkConfig, load_network_config, read_key

log = logging.getLogger("network")
ACK_TIMEOUT = 20.0  # s of wall time a world waits for an agent's acknowledgement before counting it gone


def _cameras(cfg: NetworkConfig, spec) -> list[str]:
    return [c.name for c in cfg.cameras] if cfg.cameras else [c.name for c in spec.cameras]


def _partitioned(spec, t: float, a: str, b: str) -> bool:
    return any(p.at <= t < p.until and ((a in p.group) != (b in p.group)) for p in spec.partitions)


def _side(spec, t: float, camera: str) -> frozenset[int]:
    """The partitions (by index) that hold `camera` in their group at t; empty: the main side."""
    return frozenset(i for i, p in enumerate(spec.partitions) if p.at <= t < p.until and camera in p.group)


def run_agent(cfg: NetworkConfig, base: Path, camera: str, timeout: float = 60.0) -> int:
    from fakes.building.spec import load_building
    from network.agent import AgentConfig, CameraAgent
    from network.sim import markers_of
    from network.zenoh_bus import ZenohBus

    spec = load_building(base / cfg.world)
    names = _cameras(cfg, spec)
    if camera not in names:
        from core.errors import ConfigError
        raise ConfigError(f"--camera: {camera!r} is not one of the config's cameras {names}")
    entry = next((c for c in cfg.cameras if c.name == camera), None)
    source = entry.source if entry else "sim"
    cam = next((c for c in spec.cameras if c.name == camera), None)
    width = entry.width if entry else cam.width
    height = entry.height if entry else cam.height
    key = read_key(cfg, base)
    bus = ZenohBus(cfg, camera, names.index(camera), len(names), key, base)
    agent = CameraAgent(AgentConfig(camera, width, height, cfg.persistence), markers_of(spec), peers=names)
    states: queue.Queue = queue.Queue()
    bus.subscribe_raw("sim/state", lambda k, p: states.put(p))
    bus.subscribe_raw("sim/stop", lambda k, p: states.put(b"stop"))
    frames = sightings = 0
    heard: dict[str, int] = {}
    across: dict[str, int] = {}  # messages heard from the other side of a partition while it lasted
    cuts: list[dict] = []
    # A partition is made real by reopening the Zenoh session (network/zenoh_bus.py); with a deployment's own
    # Zenoh file the endpoints are the file's, so there it is emulated: what crosses it is dropped on receipt.
    emulate = cfg.zenoh.config_file is not None
    side: frozenset[int] = frozenset()

    def handle(t: float) -> None:
        nonlocal heard
        while True:
            try:
                msg = bus.inbox.get_nowait()
            except queue.Empty:
                return
            if emulate and _partitioned(spec, t, msg.sender, camera):
                continue
            # sent from the other side while the cut lasted (the world's robots stay reachable from both sides:
            # the world process hosts them and must reach every agent to step it)
            if msg.sender in names and _partitioned(spec, msg.t, msg.sender, camera):
                across[msg.sender] = across.get(msg.sender, 0) + 1
            heard[msg.sender] = heard.get(msg.sender, 0) + 1
            for reply in agent.on_message(msg, t):
                bus.publish(reply)

    try:
        if source != "sim":
            return _run_real_camera(agent, bus, source, handle)
        from fakes.building.render import CameraView
        view = CameraView(spec, cam)
        while True:
            try:
                payload = states.get(timeout=timeout)
            except queue.Empty:
                log.error("%s: no world state for %.0f s, stopping", camera, timeout)
                return 1
            if payload == b"stop":
                break
            state = json.loads(payload)
            if state["k"] < 0:  # the world's roll call before step 1: only say we are here
                bus.put_raw(f"sim/ack/{camera}", json.dumps({"k": state["k"]}).encode())
                continue
            t = state["t"]
            handle(t)
            # cut off one step early (before anyone publishes at a time inside the cut: the world sends the
            # next state only after this agent's acknowledgement), rejoined at the first step after it
            now_side = _side(spec, t + 1.0 / cfg.fps, camera) or _side(spec, t, camera)
            if now_side != side and not emulate:
                side = now_side
                mates = [i for i, n in enumerate(names)
                         if n != camera and (_side(spec, t + 1.0 / cfg.fps, n) or _side(spec, t, n)) == side]
                reached = bus.reopen([*mates] if side else None)
                cuts.append({"t": round(t, 2), "cut": bool(side), "with": [names[i] for i in mates] if side else
                             [n for n in names if n != camera], "peers": reached})
                log.info("%s: %s at %.1f s (%d peers)", camera, "cut off" if side else "rejoined", t, reached)
            if not state["cameras"].get(camera, {"alive": True})["alive"]:
                log.warning("%s: killed at %.1f s", camera, t)
                return 0
            img = view.render(state)
            for m in agent.on_frame(img, t):
                if type(m).__name__ == "Sighting":
                    sightings += 1
                bus.publish(m)
            frames += 1
            bus.put_raw(f"sim/ack/{camera}", json.dumps({"k": state["k"]}).encode())
        report = {"camera": camera, "frames": frames, "sightings": sightings, "heard": heard,
                  "heard_across_cut": across, "cuts": cuts,
                  "neighbours": agent.nmap.neighbours(), "rejected": bus.rejected,
                  "routes": {r: list(v.path) for r, v in agent.routes.items()}}
        bus.put_raw(f"sim/report/{camera}", json.dumps(report).encode())
        time.sleep(0.3)  # let the report leave before the session closes (not a lockstep path)
        return 0
    finally:
        bus.close()


def _run_real_camera(agent, bus, source: str, handle) -> int:
    import cv2
    from core.errors import ConfigError

    cap = cv2.VideoCapture(source)
    if not cap.isOpened():
        raise ConfigError(f"cameras.{agent.name}.source: cannot open {source!r} (a V4L2 device or an RTSP URL)")
    try:
        while True:
            ok, img = cap.read()
            t = time.monotonic()
            if not ok:
                log.error("%s: %s gave no frame, stopping", agent.name, source)
                return 1
            if img.shape[1] != agent.cfg.width or img.shape[0] != agent.cfg.height:
                img = cv2.resize(img, (agent.cfg.width, agent.cfg.height))
            handle(t)
            for m in agent.on_frame(img, t):
                bus.publish(m)
    finally:
        cap.release()


def run_world(cfg: NetworkConfig, base: Path, duration: float, requests: list[tuple[float, str, float, float]],
              summary: str | None) -> int:
    from fakes.building.spec import load_building
    from fakes.building.world import BuildingWorld
    from network.fleet import Fleet
    from network.messages import Request, Route
    from network.robot_agent import RobotAgent
    from network.zenoh_bus import ZenohBus

    spec = load_building(base / cfg.world)
    names = _cameras(cfg, spec)
    key = read_key(cfg, base)
    bus = ZenohBus(cfg, "world", -1, len(names), key, base)
    world = BuildingWorld(spec)
    robots = {r.name: RobotAgent(r.name) for r in spec.robots}
    fleet = Fleet(world, robots)
    acks: queue.Queue = queue.Queue()
    reports: dict[str, dict] = {}
    bus.subscribe_raw("sim/ack/*", lambda k, p: acks.put((k.rsplit("/", 1)[-1], json.loads(p)["k"])))
    bus.subscribe_raw("sim/report/*", lambda k, p: reports.__setitem__(k.rsplit("/", 1)[-1], json.loads(p)))
    live = set(names)
    routes: list[dict] = []
    arrived: list[str] = []
    dt = 1.0 / cfg.fps
    pending = sorted(requests)
    k = 0
    try:
        # Wait (bounded) until every agent is connected: each acknowledges a "hello" state.
        start = time.monotonic()
        ready: set[str] = set()
        while ready != live and time.monotonic() - start < ACK_TIMEOUT:
            bus.put_raw("sim/state", json.dumps({**world.state(), "k": -1}).encode())
            try:
                while True:
                    cam, kk = acks.get(timeout=0.5)
                    ready.add(cam)
            except queue.Empty:
                pass
        if ready != live:
            log.error("agents never connected: %s", sorted(live - ready))
            return 1
        while world.t < duration - 1e-9:
            while pending and pending[0][0] <= world.t:
                _, cam, u, v = pending.pop(0)
                bus.publish(Request("operator", world.t, cam, u, v))
            fleet.drive()
            world.step(dt)
            fleet.odometry()
            k += 1
            state = {**world.state(), "k": k}
            bus.put_raw("sim/state", json.dumps(state).encode())
            expect = {c for c in live if state["cameras"][c]["alive"]}
            live = expect
            got: set[str] = set()
            deadline = time.monotonic() + ACK_TIMEOUT
            while got != expect and time.monotonic() < deadline:
                try:
                    cam, kk = acks.get(timeout=0.2)
                except queue.Empty:
                    continue
                if kk == k:
                    got.add(cam)
            if got != expect:
                log.warning("no acknowledgement from %s at step %d: counted gone", sorted(expect - got), k)
                live = got
            while True:
                try:
                    msg = bus.inbox.get_nowait()
                except queue.Empty:
                    break
                if isinstance(msg, Route) and msg.sender == msg.path[-1]:
                    routes.append({"t": round(world.t, 2), "robot": msg.robot, "path": list(msg.path)})
                for ra in robots.values():
                    before = list(ra.arrived_calls)
                    for reply in ra.on_message(msg, world.t):
                        bus.publish(reply)
                    if ra.arrived_calls != before:
                        arrived.append(ra.arrived_calls[-1])
        bus.put_raw("sim/stop", b"stop")
        end = time.monotonic() + 10.0
        while set(reports) != live and time.monotonic() < end:
            time.sleep(0.1)  # collecting the agents' last reports over the network
        out = {"t": round(world.t, 2), "steps": k, "cameras": names, "live": sorted(live),
               "positions": {c.name: [c.x, c.y] for c in spec.cameras}, "floor": [spec.width, spec.depth],
               "blocks": [[b.x0, b.y0, b.x1, b.y1] for b in spec.blocks],
               "reports": reports, "routes": routes, "arrived": arrived, "rejected": bus.rejected}
        text = json.dumps(out, indent=1, sort_keys=True)
        if summary:
            Path(summary).write_text(text + "\n")
        print(text)
        return 0
    finally:
        bus.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m network.process")
    ap.add_argument("role", choices=["agent", "world"])
    ap.add_argument("config")
    ap.add_argument("--camera", default=None)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--request", action="append", default=[], metavar="T:CAMERA:U:V")
    ap.add_argument("--summary-json", default=None)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--log-level", default="WARNING")
    args = ap.parse_args(argv)
    logging.basicConfig(level=getattr(logging, args.log_level.upper(), logging.WARNING),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    cfg = load_network_config(args.config, args.overrides)
    base = Path.cwd()
    if args.role == "agent":
        if not args.camera:
            ap.error("agent needs --camera NAME")
        return run_agent(cfg, base, args.camera)
    reqs = []
    for r in args.request:
        t, cam, u, v = r.split(":")
        reqs.append((float(t), cam, float(u), float(v)))
    return run_world(cfg, base, args.duration, reqs, args.summary_json)


if __name__ == "__main__":
    sys.exit(main())
