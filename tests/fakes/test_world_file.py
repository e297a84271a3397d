"""World files: the default loads, every bad file is reported by its key path, every key is documented."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from core.errors import ConfigError
from core.schema import load
from fakes import world_file as wf
from fakes.world_file import DEFAULT_WORLD, WorldSpec, load_world, world_from_dict

ROOT = Path(__file__).resolve().parents[2]


def _write(tmp_path: Path, data) -> Path:
    p = tmp_path / "w.yaml"
    p.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return p


def _problems(tmp_path: Path, data) -> list[str]:
    with pytest.raises(ConfigError) as ei:
        load_world(_write(tmp_path, data))
    assert str(_write(tmp_path, data)) in str(ei.value)  # the file is named
    return ei.value.problems


def test_default_world_is_the_promised_scenario():
    spec = load_world(DEFAULT_WORLD)
    assert spec.duration == 60.0
    assert 7.0 <= spec.room.width <= 9.0 and 5.0 <= spec.room.depth <= 7.0
    ball = spec.targets[0]
    assert ball.shape == "ball" and ball.size == pytest.approx(0.2)
    assert ball.colour[0] > 180 and ball.colour[1] < 60 and ball.colour[2] < 60
    assert 0.2 <= ball.path.speed <= 0.4 and ball.path.loop
    start = ball.path.waypoints[0]
    d = ((start[0] - spec.robot.x) ** 2 + (start[1] - spec.robot.y) ** 2) ** 0.5
    assert 1.5 <= d <= 2.0
    for dist in spec.distractors:  # none of them red
        r, g, b = dist.colour
        assert not (r > 150 and g < 90 and b < 90), dist


def test_every_example_world_loads():
    files = sorted((ROOT / "worlds").glob("*.yaml"))
    assert files
    for f in files:
        load_world(f)


def test_negative_speed_is_named_by_path(tmp_path):
    probs = _problems(tmp_path, {"targets": [{"path": {"speed": -1.0}}]})
    assert probs == ["targets.0.path.speed: -1.0 is out of range, expected at least 0.0 m/s"]


def test_unknown_key_suggests_the_near_one(tmp_path):
    probs = _problems(tmp_path, {"room": {"widht": 5}})
    assert len(probs) == 1 and probs[0].startswith("room.widht: unknown key (did you mean `width`?)")


def test_bad_shape_lists_the_choices(tmp_path):
    probs = _problems(tmp_path, {"targets": [{"shape": "cube"}]})
    assert probs == ["targets.0.shape: got 'cube', expected one of 'ball', 'disc', 'person'"]


def test_colour_channel_out_of_range(tmp_path):
    probs = _problems(tmp_path, {"obstacles": [{"colour": [300, 0, 0]}]})
    assert len(probs) == 1 and probs[0].startswith("obstacles.0: colour: [300, 0, 0]")
    assert "0..255" in probs[0]


def test_colour_of_wrong_length(tmp_path):
    probs = _problems(tmp_path, {"targets": [{"colour": [1, 2]}]})
    assert probs == ["targets.0.colour: got a list of 2 items, expected 3"]


def test_waypoint_outside_room(tmp_path):
    probs = _problems(tmp_path, {"room": {"width": 4, "depth": 4},
                                 "targets": [{"path": {"waypoints": [[1, 1], [5, 1]], "speed": 0.2}}]})
    assert len(probs) == 1 and "targets.0.path.waypoints.1: (5.0, 1.0) is outside the room" in probs[0]


def test_robot_starting_inside_an_obstacle(tmp_path):
    probs = _problems(tmp_path, {"robot": {"x": 2.0, "y": 2.0},
                                 "obstacles": [{"shape": "cylinder", "x": 2.1, "y": 2.0, "radius": 0.3}]})
    assert probs == ["(top level): robot: start (2.0, 2.0) is inside obstacles.0, expected a free spot"]


def test_several_problems_reported_at_once(tmp_path):
    probs = _problems(tmp_path, {"duration": "long", "lighting": {"brightness": -2},
                                 "faults": [{"device": "arm", "at": 1}]})
    assert len(probs) == 3
    assert any(p.startswith("duration: got 'long', expected a number") for p in probs)
    assert any(p.startswith("lighting.brightness: -2.0 is out of range") for p in probs)
    assert any(p.startswith("faults.0.device: got 'arm'") for p in probs)


def test_disappear_before_appear(tmp_path):
    probs = _problems(tmp_path, {"occluders": [{"appear_at": 5, "disappear_at": 2}]})
    assert len(probs) == 1 and probs[0].startswith("occluders.0: disappear_at: 2.0 must be later")


def test_duplicate_target_names(tmp_path):
    probs = _problems(tmp_path, {"targets": [{"name": "a"}, {"name": "a"}]})
    assert len(probs) == 1 and "duplicate name" in probs[0]


def test_yaml_syntax_error_names_the_line(tmp_path):
    with pytest.raises(ConfigError, match=r"line 3, column 1: YAML syntax error"):
        load_world(_write(tmp_path, "room:\n  width: [1, 2\n"))


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_world(tmp_path / "nope.yaml")


def test_overrides_apply_and_are_validated():
    spec = load_world(DEFAULT_WORLD, ["targets.0.path.speed=0.5", "duration=10"])
    assert spec.targets[0].path.speed == 0.5 and spec.duration == 10.0
    with pytest.raises(ConfigError, match=r"targets.0.path.speed: -3.0 is out of range"):
        load_world(DEFAULT_WORLD, ["targets.0.path.speed=-3"])


def test_empty_file_is_an_empty_room(tmp_path):
    spec = load_world(_write(tmp_path, ""))
    assert spec.targets == [] and spec.room.width == 8.0


def _all_schema_classes():
    return [c for c in vars(wf).values() if dataclasses.is_dataclass(c) and isinstance(c, type)]


def test_every_key_is_documented():
    doc = (ROOT / "docs" / "readme" / "worlds.md").read_text() + (ROOT / "docs" / "reference" / "world.md").read_text()
    documented = {key.rsplit(".", 1)[-1] for key in re.findall(r"`([\w.\[\]]+)`", doc)}  # `room.floor.tile` -> tile
    missing = [f"{cls.__name__}.{f.name}" for cls in _all_schema_classes() for f in dataclasses.fields(cls)
               if f.name not in documented]
    assert not missing, missing


_scalars = st.one_of(st.none(), st.booleans(), st.integers(-1000, 1000), st.floats(allow_nan=True),
                     st.text(max_size=5))
_keys = st.sampled_from(["room", "targets", "path", "speed", "waypoints", "colour", "size", "shape", "x",
                         "faults", "at", "width", "obstacles", "radius", "lighting", "drift", "bogus"])
_junk = st.recursive(_scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(_keys, inner, max_size=4)), max_leaves=20)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_junk)
def test_any_junk_gives_a_world_or_a_config_error(data):
    """The world-file parser never crashes with anything but a ConfigError naming a path."""
    try:
        spec = world_from_dict(data)
    except ConfigError as exc:
        assert exc.problems and all(":" in p for p in exc.problems)
    else:
        assert isinstance(spec, WorldSpec)


@settings(max_examples=60, deadline=None)
@given(st.floats(-5, 5, allow_nan=False), st.floats(0.1, 3.0))
def test_speed_bound_is_exact(speed, size):
    data = {"targets": [{"size": size, "path": {"speed": speed}}]}
    if speed < 0:
        with pytest.raises(ConfigError, match="targets.0.path.speed"):
            world_from_dict(data)
    else:
        assert load(WorldSpec, data).targets[0].path.speed == speed
