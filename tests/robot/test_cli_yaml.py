"""Config files read as YAML 1.2 with duplicate keys refused; an empty config is the default robot (issue 14)."""

from __future__ import annotations

import dataclasses

import math
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from behaviours.follow_config import FollowConfig
from core.errors import ConfigError
from core.yaml12 import load_yaml12
from robot.config import load_config
from vision.config import PerceptionConfig


def test_a_repeated_key_names_its_path_and_both_lines(tmp_path: Path) -> None:
    f = tmp_path / "twice.yaml"
    f.write_text("base:\n  type: sim\n  max_v: 0.3\nname: x\nbase:\n  type: sim\n  max_v: 2.5\n")
    with pytest.raises(ConfigError) as exc:
        load_config(f)
    assert "base: key given twice, on line 1 and line 5" in str(exc.value) and str(f) in str(exc.value)
    f.write_text("base:\n  type: sim\n  max_v: 0.3\n  max_v: 2.5\n")
    with pytest.raises(ConfigError, match=r"base\.max_v: key given twice, on line 3 and line 4"):
        load_config(f)


def test_yaml_1_2_numbers_and_booleans() -> None:
    data = load_yaml12("a: 1e1\non: 1\nyes: no\nb: 010\nc: 0x1f\nd: -.inf\ne: ~\nf: True\ng: off\n")
    assert data == {"a": 10.0, "on": 1, "yes": "no", "b": 10, "c": 31, "d": -math.inf, "e": None, "f": True,
                    "g": "off"}


def test_1e1_is_accepted_as_a_number_in_a_config(tmp_path: Path) -> None:
    f = tmp_path / "sci.yaml"
    f.write_text("sim:\n  duration: 1e1\n")
    assert load_config(f).sim.duration == 10.0


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(st.text("abcxyz", min_size=1, max_size=3), st.integers() | st.booleans(), max_size=6))
def test_any_mapping_round_trips_and_a_duplicate_is_always_caught(d: dict) -> None:
    """Property: what PyYAML writes, the 1.2 reader reads back; writing a key twice is always an error."""
    import yaml

    text = yaml.safe_dump(d)
    assert load_yaml12(text) == d
    if d:
        key = next(iter(d))
        with pytest.raises(ConfigError, match="key given twice"):
            load_yaml12(text + f"{key}: 1\n")


@pytest.mark.parametrize("text", ["", "name: partial\n", "# nothing but a comment\n"])
def test_an_empty_or_partial_config_is_the_default_follower(tmp_path: Path, text: str) -> None:
    f = tmp_path / "c.yaml"
    f.write_text(text)
    cfg = load_config(f)
    assert isinstance(cfg.perception, PerceptionConfig) and isinstance(cfg.behaviour, FollowConfig)


def test_a_binary_config_is_one_clear_error(tmp_path: Path) -> None:
    f = tmp_path / "bin.yaml"
    f.write_bytes(b"\x00\xff\xfe\x80 binary")
    with pytest.raises(ConfigError, match="not a text file"):
        load_config(f)


def test_evi_d31_is_accepted_as_the_readme_lists_it() -> None:
    cfg = load_config("configs/pioneer.yaml", ["pantilt.model=EVI-D31"])
    assert cfg.pantilt.model == "EVI-D31"


def test_a_partial_section_keeps_the_rest_of_its_default() -> None:
    """`--set behaviour.turn.kd=0.1` took the turn loop's P from its default 1.8 to PidGains' bare 1.0.

    A section given in part is the section's own default with those keys changed, as a partial config
    is the default follower with those keys changed (issue 14, item 5).
    """
    default = load_config(None).behaviour
    cfg = load_config(None, ["behaviour.turn.kd=0.1", "behaviour.pan.ki=0.1"]).behaviour
    assert cfg.turn == dataclasses.replace(default.turn, kd=0.1)
    assert cfg.pan == dataclasses.replace(default.pan, ki=0.1)
    assert cfg.distance_pid == default.distance_pid


def test_a_partial_pwm_channel_keeps_its_default_channel() -> None:
    """`--set base.throttle.inverted=true` put the throttle on channel 1 (the class default), the steering's."""
    base = load_config("configs/pwm.yaml", ["base.throttle.inverted=true"]).base
    assert base.throttle.inverted and base.throttle.channel == 3 and base.steering.channel == 1
