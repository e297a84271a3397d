"""Mutual TLS and access control over real Zenoh sessions, with the shipped configs/network/zenoh-secure.json5.

Each session runs in its own process (tests/network/tls_peer.py) on a free
loopback port with throw-away certificates from network.certs; every wait is
bounded (a few seconds of puts, a subprocess timeout). A put that must not
arrive is checked against a put on the same link that must, so a silent link
cannot pass for a refused one.
"""

from __future__ import annotations

import importlib.util
import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "configs" / "network" / "zenoh-secure.json5"
PEER = Path(__file__).with_name("tls_peer.py")
SECONDS = 2.5
pytestmark = [pytest.mark.slow,  # several Zenoh processes, ~3 s of puts each
              pytest.mark.skipif(importlib.util.find_spec("zenoh") is None, reason="eclipse-zenoh not installed")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def certs(tmp_path):
    """A throw-away CA with the agents named in the shipped ACL, plus one name the ACL does not know."""
    pytest.importorskip("cryptography")
    from network.certs import make_certs
    d = tmp_path / "certs"
    make_certs(d, ["camera-A", "camera-B", "robot-r1", "intruder"])
    return d


def _secure(certs: Path, name: str, listen=(), connect=(), acl: bool = True, puts=()) -> dict:
    return {"secure": {"config_file": str(SHIPPED), "certs": str(certs), "name": name, "listen": list(listen),
                       "connect": list(connect), "access_control": acl},
            "puts": list(puts), "listen": "building/net/**", "seconds": SECONDS}


def _run(listener: dict, others: list[dict]) -> tuple[dict, list[dict]]:
    """Start `listener`, wait for it to be open, run `others` at once; every result as parsed JSON."""
    procs = []
    first = subprocess.Popen([sys.executable, str(PEER), json.dumps(listener)], cwd=ROOT, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        assert first.stdout.readline().strip() == "ready", first.stderr.read()
        procs = [subprocess.Popen([sys.executable, str(PEER), json.dumps(o)], cwd=ROOT, text=True,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE) for o in others]
        outs = [p.communicate(timeout=60) for p in procs]
        head, err = first.communicate(timeout=60)
    finally:
        for p in [first, *procs]:
            if p.poll() is None:
                p.kill()
                p.communicate()
    assert first.returncode == 0, err
    results = []
    for p, (out, err) in zip(procs, outs):
        assert p.returncode == 0, err
        results.append(json.loads(out.strip().splitlines()[-1]))
    return json.loads(head.strip().splitlines()[-1]), results


def test_two_camera_agents_exchange_a_sighting_over_mutual_tls(certs):
    from network.messages import Sighting, decode, encode
    key = b"site-key"
    seen = Sighting("B", 12.5, "r1", 320.0, 240.0, (3, 2), 1.25, True)
    ep = f"tls/127.0.0.1:{_free_port()}"
    talker = _secure(certs, "camera-B", connect=[ep], puts=["building/net/sighting/B"])
    talker["payloads"] = {"building/net/sighting/B": encode(seen, key).hex()}
    a, [b] = _run(_secure(certs, "camera-A", listen=[ep], puts=["building/net/sighting/A"]), [talker])
    assert a["peers"] == 1 and b["peers"] == 1
    assert decode(bytes.fromhex(a["payloads"]["building/net/sighting/B"]), key) == seen
    assert "building/net/sighting/A" in b["heard"]


def test_a_peer_without_a_certificate_from_the_sites_ca_neither_hears_nor_is_heard(certs, tmp_path):
    from network.certs import make_certs
    rogue = tmp_path / "rogue"
    make_certs(rogue, ["camera-B"])  # the right name, signed by another CA
    ep = f"tls/127.0.0.1:{_free_port()}"
    # and one with no client certificate at all: TLS to the agent, trusting its CA, but not mutual
    bare = {"config": json.dumps({"mode": "peer", "scouting": {"multicast": {"enabled": False}}, "connect": {"endpoints": [ep]},
                                  "transport": {"link": {"tls": {"root_ca_certificate": str(certs / "ca.pem")}}}}),
            "puts": ["building/net/route/bare"], "listen": "building/net/**", "seconds": SECONDS}
    a, [r, n] = _run(_secure(certs, "camera-A", listen=[ep], puts=["building/net/guidance/A"]),
                     [_secure(rogue, "camera-B", connect=[ep], acl=False, puts=["building/net/route/B"]), bare])
    assert a["peers"] == 0 and r["peers"] == 0 and n["peers"] == 0
    assert a["heard"] == ["building/net/guidance/A"]  # its own put only
    assert "building/net/guidance/A" not in r["heard"] and "building/net/guidance/A" not in n["heard"]


def test_access_control_lets_only_camera_agents_publish_sightings_and_routes(certs):
    ep = f"tls/127.0.0.1:{_free_port()}"
    # The peers that should be refused run with access control off on their own side: the camera's
    # ingress rules alone must stop them.
    a, [b, robot, intruder] = _run(
        _secure(certs, "camera-A", listen=[ep]),
        [_secure(certs, "camera-B", connect=[ep], puts=["building/net/sighting/B", "building/net/route/B"]),
         _secure(certs, "robot-r1", connect=[ep], acl=False,
                 puts=["building/net/answer/r1", "building/net/sighting/r1", "building/net/guidance/r1"]),
         _secure(certs, "intruder", connect=[ep], acl=False,
                 puts=["building/net/route/intruder", "building/net/sighting/intruder"])])
    assert robot["peers"] >= 1 and intruder["peers"] >= 1  # TLS let them in: the refusal below is the ACL's
    assert {"building/net/sighting/B", "building/net/route/B"} <= set(a["heard"])
    assert "building/net/answer/r1" in a["heard"]  # a robot may answer a call ...
    assert "building/net/sighting/r1" not in a["heard"]  # ... but not report sightings
    assert "building/net/guidance/r1" not in a["heard"]  # ... nor guide
    assert not [k for k in a["heard"] if k.endswith("/intruder")]
