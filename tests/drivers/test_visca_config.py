"""VISCA config: defaults, bounds and port checks reported by key; position_at for capture-time stamping."""

from __future__ import annotations

import math

import pytest

from core.errors import ConfigError
from core.schema import load
from drivers.visca.config import ViscaConfig
from visca_rig import Rig


def test_defaults_and_a_good_ip_section():
    cfg = load(ViscaConfig, {"type": "visca", "port": "udp://192.168.0.100:52381", "model": "EVI-D70"})
    assert (cfg.model, cfg.address, cfg.baud, cfg.fake) == ("EVI-D70", 1, 9600, False)


@pytest.mark.parametrize("data, words", [
    ({"model": "EVI-D90"}, "model"),
    ({"port": "udp://camera"}, "needs a host and a port number"),
    ({"port": "udp://10.0.0.2:52381", "address": 2}, "always uses camera address 1"),
    ({"address": 9}, "address"),
    ({"ack_timeout": 0}, "ack_timeout"),
    ({"prot": "/dev/ttyUSB0"}, "prot"),
])
def test_bad_sections_name_the_key(data, words):
    with pytest.raises(ConfigError, match=words):
        load(ViscaConfig, {"type": "visca", **data}, source="pioneer.yaml")


def test_position_at_interpolates_between_answers():
    r = Rig()
    try:
        r.cam.open()
        r.cam.move_rate(math.radians(-27.0), 0.0)
        r.run(0.6)
        hist = list(r.cam._history)[-3:]
        a, b = hist[0], hist[1]
        mid = r.cam.position_at((a.timestamp + b.timestamp) / 2)
        assert mid.pan == pytest.approx((a.pan + b.pan) / 2) and mid.moving
        assert r.cam.position_at(r.clock.now() + 1.0) == r.cam.position()
    finally:
        r.close()
