"""Camera agents as separate processes over Zenoh (loopback peers), signed; a foreign peer is not heard.

Two of the building's cameras run as their own processes beside the world
process for 12 s of simulated time: they learn that they overlap from each
other's sightings over Zenoh. Meanwhile a peer without the network's key
publishes a forged route and guidance for a robot: every receiver drops
them, and the robot is never sent anywhere.
"""

from __future__ import annotations

import json
import os
import random
import subprocess
import sys
import threading
from pathlib import Path

import pytest

zenoh = pytest.importorskip("zenoh")

from network.messages import Guidance, Route, encode  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def intruder(port: int, stop: threading.Event) -> None:
    """A peer without the key that dials the world and both agents (gossip is off: nobody introduces it)."""
    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("connect/endpoints", json.dumps([f"tcp/127.0.0.1:{port + i}" for i in range(3)]))
    # dial again every 0.2 s until each is up (Zenoh backs off to 4 s, longer than the agents wait to start)
    conf.insert_json5("connect/retry", '{"period_init_ms": 200, "period_max_ms": 200, "period_increase_factor": 1}')
    s = zenoh.open(conf)
    try:
        while not stop.wait(0.2):
            s.put("building/net/route/B", encode(Route("B", 1.0, "B-9", "r1", ("A", "B"), 10.0, 10.0), b"guess"))
            s.put("building/net/guidance/A", encode(Guidance("A", 1.0, "r1", "B-9", 0, 3.0), b"guess"))
    finally:
        s.close()


@pytest.mark.slow  # three processes for 12 s of simulated building (~30 s on 2 loaded cores)
def test_two_agent_processes_learn_their_overlap_and_ignore_a_foreign_peer(tmp_path):
    key = tmp_path / "network.key"
    key.write_bytes(os.urandom(24).hex().encode())
    cfg = tmp_path / "network.yaml"
    port = random.randrange(20000, 60000, 10)
    cfg.write_text(f"name: building\nworld: worlds/network/building.yaml\nkey_file: {key}\n"
                   f"cameras: [{{name: A}}, {{name: B}}]\nzenoh: {{base_port: {port}}}\n")
    out = tmp_path / "summary.json"
    stop = threading.Event()
    spy = threading.Thread(target=intruder, args=(port - 1, stop), daemon=True)
    spy.start()
    try:
        proc = subprocess.run([sys.executable, "-m", "robot.cli", "network", str(cfg), "--duration", "12",
                               "--summary-json", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=240)
    finally:
        stop.set()
        spy.join(timeout=10)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads(out.read_text())
    assert s["steps"] == 120 and sorted(s["reports"]) == ["A", "B"]
    a, b = s["reports"]["A"], s["reports"]["B"]
    assert a["frames"] == b["frames"] == 120 and a["heard"].get("B", 0) > 10 and b["heard"].get("A", 0) > 10
    assert a["neighbours"] == ["B"] and b["neighbours"] == ["A"]
    assert s["routes"] == [] and s["rejected"] > 0  # the forged route never reached the robots
    assert a["rejected"] > 0 and b["rejected"] > 0


def test_robot_network_refuses_an_unknown_camera_and_a_bad_key(tmp_path, capsys):
    from robot.cli import main

    assert main(["network", str(ROOT / "configs" / "network" / "building.yaml"), "--camera", "Z"]) == 2
    assert "--camera: 'Z' is not one of ['A', 'B', 'C', 'D', 'E']" in capsys.readouterr().err
    bad = tmp_path / "n.yaml"
    bad.write_text("zenoh: {mode: mesh}\n")
    assert main(["network", str(bad)]) == 2
    assert "zenoh.mode" in capsys.readouterr().err


@pytest.mark.slow  # three processes for 14 s of simulated building (~30 s on 2 loaded cores)
def test_a_partition_is_a_real_cut_between_zenoh_peers_and_heals(tmp_path):
    """C and E (their views overlap) as processes; from 4 s to 10 s E is cut off: its session reopens where
    C cannot reach it, and nothing C sends while the cut lasts arrives at E, nor E's at C. Nobody drops
    anything on receipt here: what does not arrive was never delivered. Before and after, they hear each other."""
    world = tmp_path / "world.yaml"
    world.write_text((ROOT / "worlds" / "network" / "building.yaml").read_text()
                     + "partitions:\n  - {at: 4.0, until: 10.0, group: [E]}\n")
    cfg = tmp_path / "network.yaml"
    port = random.randrange(20000, 60000, 10)
    cfg.write_text(f"name: building\nworld: {world}\ncameras: [{{name: C}}, {{name: E}}]\n"
                   f"zenoh: {{base_port: {port}}}\n")
    out = tmp_path / "summary.json"
    proc = subprocess.run([sys.executable, "-m", "robot.cli", "network", str(cfg), "--duration", "14",
                           "--summary-json", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads(out.read_text())
    c, e = s["reports"]["C"], s["reports"]["E"]
    assert c["frames"] == e["frames"] == 140
    assert c["heard_across_cut"] == {} and e["heard_across_cut"] == {}
    assert c["cuts"] == []  # the main side did nothing: E went away from it
    cut, back = e["cuts"]
    assert cut["cut"] and cut["with"] == [] and cut["peers"] == 1 and 3.8 <= cut["t"] < 4.0  # only the world
    assert not back["cut"] and back["peers"] >= 2 and 10.0 <= back["t"] < 10.2
    assert c["heard"].get("E", 0) > 10 and e["heard"].get("C", 0) > 10  # before and after the cut
