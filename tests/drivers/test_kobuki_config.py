"""The Kobuki config section: defaults, validation by path, and what the robot's assembly imports."""

from __future__ import annotations

import pytest

from core.errors import ConfigError
from drivers.kobuki.config import KobukiConfig
from core.schema import load


def test_defaults_and_a_typical_section():
    cfg = load(KobukiConfig, {"type": "kobuki", "port": "/dev/ttyUSB0", "command_timeout": 0.5}, "robot.yaml",
               "base")
    assert cfg.port == "/dev/ttyUSB0" and cfg.baud == 115200 and cfg.command_timeout == 0.5
    assert cfg.fake is False and cfg.heading == "gyro" and cfg.reconnect is False


def test_bad_keys_are_named_by_path():
    with pytest.raises(ConfigError) as err:
        load(KobukiConfig, {"type": "kobuki", "max_speed": 2.0, "heading": "compass", "prot": "/dev/x"},
             "robot.yaml", "base")
    text = str(err.value)
    assert "base.max_speed" in text and "base.heading" in text and "base.prot" in text


def test_assembly_names_resolve():
    from drivers.kobuki.driver import KobukiBase
    from fakes.kobuki.firmware import make_fake
    from drivers.interfaces import DriveBase, Pollable, Speaker

    assert issubclass(KobukiBase, DriveBase) and issubclass(KobukiBase, Speaker)
    assert isinstance(KobukiBase(KobukiConfig(), clock=None), Pollable)
    assert callable(make_fake)
