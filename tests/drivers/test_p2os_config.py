"""The p2os config section: defaults, bounds and cross-field checks reported by key."""

from __future__ import annotations

import pytest

from core.errors import ConfigError
from drivers.p2os.config import P2OSConfig
from core.schema import load


def test_minimal_section_loads_with_safe_defaults() -> None:
    cfg = load(P2OSConfig, {"type": "p2os", "port": "socket://127.0.0.1:8101"})
    assert cfg.baud == 9600 and cfg.max_speed == 0.5 and cfg.fake is False and cfg.drive_command == "vel"
    assert cfg.pulse_interval < 2.0  # inside the firmware's 2 s watchdog


@pytest.mark.parametrize("data, words", [
    ({"baud": 12345}, ["baud", "9600, 19200, 38400, 57600, 115200"]),
    ({"model": "roomba"}, ["model", "p3dx-sh"]),
    ({"max_speed": 5.0}, ["max_speed", "at most"]),
    ({"drive_command": "pwm"}, ["drive_command", "'vel'"]),
    ({"bauds": 9600}, ["bauds", "did you mean `baud`"]),
    ({"stale_after": 2.0, "lost_after": 1.0}, ["lost_after", "stale_after"]),
    ({"port": " "}, ["port", "empty"]),
])
def test_mistakes_are_named_by_key(data: dict, words: list[str]) -> None:
    with pytest.raises(ConfigError) as err:
        load(P2OSConfig, {"type": "p2os", **data}, source="pioneer.yaml", path="base")
    msg = str(err.value)
    assert msg.startswith("pioneer.yaml: base")
    for w in words:
        assert w in msg
