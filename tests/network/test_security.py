"""A robot takes guidance only from its own network: a peer without the network's key is not heard."""

from __future__ import annotations

from network.bus import InProcessBus
from network.messages import Guidance, Route, encode
from network.robot_agent import RobotAgent

KEY = b"building-4-network-key"


def robot_on_bus():
    bus = InProcessBus()
    ra = RobotAgent("r1")
    ra.odometry(0.0, 0.0)
    bus.join("robot/r1", lambda m: ra.on_message(m, 1.0), KEY)
    bus.publish("C", Route("C", 0.5, "C-1", "r1", ("A", "C"), 300.0, 200.0), key=KEY)
    bus.flush()
    assert ra.busy
    return bus, ra


def test_guidance_signed_by_the_network_is_taken():
    bus, ra = robot_on_bus()
    bus.publish("A", Guidance("A", 0.9, "r1", "C-1", 0, 0.4), key=KEY)
    bus.flush()
    assert ra.goal(1.0) == 0.4


def test_guidance_from_an_unauthorised_peer_is_ignored():
    bus, ra = robot_on_bus()
    bus.inject("intruder", encode(Guidance("A", 0.9, "r1", "C-1", 0, 3.0), b"guessed-key"))
    bus.inject("intruder", encode(Guidance("A", 0.9, "r1", "C-1", 0, 3.0)))  # unsigned
    bus.inject("intruder", b"\x00garbage")
    bus.flush()
    assert ra.goal(1.0) is None and bus.rejected == 3


def test_the_deployment_zenoh_config_is_valid_for_zenoh_and_kept_whole(tmp_path):
    """The mutual-TLS + access-control example parses with Zenoh's own (strict) loader and is not overridden."""
    import json
    from pathlib import Path

    import pytest
    zenoh = pytest.importorskip("zenoh")
    from network.config import load_network_config
    from network.zenoh_bus import zenoh_config

    root = Path(__file__).resolve().parents[2]
    cfgfile = tmp_path / "n.yaml"
    cfgfile.write_text("zenoh: {config_file: configs/network/zenoh-secure.json5, router: tls/10.0.0.2:7447}\n")
    conf = zenoh_config(load_network_config(cfgfile), 0, 5, root)
    assert json.loads(conf.get_json("access_control/enabled")) is True
    assert json.loads(conf.get_json("listen/endpoints")) == ["tls/0.0.0.0:7447"]
    assert json.loads(conf.get_json("connect/endpoints")) == ["tls/10.0.0.2:7447"]
    assert json.loads(conf.get_json("transport/link/tls/enable_mtls")) is True
    with pytest.raises(Exception, match="unknown field"):
        zenoh.Config.from_json5("{transport: {link: {tls: {enable_mtsl: true}}}}")
