"""Every kind of bad config file gets one clear line: `path.to.key: what was wrong, what was expected`."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.errors import ConfigError
from robot.cli import main
from robot.config import RobotConfig, load_config

REPO = Path(__file__).resolve().parents[2]


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    return p


CASES = [
    # (file text, expected fragments of the one message)
    ("bsae:\n  type: sim\n", ["bsae: unknown key", "did you mean `base`", "expected one of"]),
    ("loop:\n  rat: 20\n", ["loop.rat: unknown key", "did you mean `rate`"]),
    ("loop:\n  rate: fast\n", ["loop.rate: got 'fast', expected a number"]),
    ("loop:\n  rate: -5\n", ["loop.rate: -5.0 is out of range, expected greater than 0"]),
    ("base:\n  type: p2oss\n", ["base.type: ", "'p2oss', expected one of", "'sim'"]),
    ("camera:\n  width: 320\n", ["camera.type: no `type` key, expected one of"]),
    ("loop:\n  rate: [20\n", ["YAML syntax error", "line "]),
    ("- base\n- camera\n", ["(top level): expected a mapping"]),
    ("camera:\n  type: sim\n  depth: 1\n", ["camera.depth: got 1, expected true or false"]),
    ("loop: [1, 2]\n", ["loop: got a list, expected a mapping"]),
    ("loop:\n  rate: 20\n  camera_timeout: 0.01\n", ["loop.camera_timeout: 0.01 s is shorter than one tick"]),
    ("camera:\n  type: sim\n  width: 8\n", ["camera.width: 8 is out of range, expected at least 16"]),
    ("base:\n  type: sim\n  ranges:\n    - {angle_deg: 400}\n", ["base.ranges.0.angle_deg: 400.0 is out of range"]),
    ("behaviour:\n  distance: '1 m'\n", ["behaviour.distance: got '1 m', expected a number"]),
    # the toy follower and detector are gone: naming them is an error that lists what is there
    ("behaviour:\n  type: simple-follow\n", ["behaviour.type: ", "'simple-follow', expected one of", "'follow'"]),
    # navigate steers by the camera network's guidance: without a network to hear it would never move
    ("behaviour:\n  type: navigate\n", ["network.config: null, expected the camera network's config file",
                                        "network.robot: \"\", expected this robot's name"]),
    ("behaviour:\n  type: navigate\n  max_speed: 9\n", ["behaviour.max_speed: 9.0 is out of range"]),
    ("perception:\n  type: colour-threshold\n", ["perception.type: got 'colour-threshold'", "'tracking'"]),
]


@pytest.mark.parametrize("text,fragments", CASES)
def test_bad_file_names_path_and_expectation(tmp_path: Path, text: str, fragments: list[str]) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(_write(tmp_path, text))
    msg = str(info.value)
    assert msg.startswith(str(tmp_path / "bad.yaml"))
    for frag in fragments:
        assert frag in msg, msg


def test_several_mistakes_are_reported_at_once(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(_write(tmp_path, "loop:\n  rate: x\n  stall_timeout: -1\nbogus: 1\n"))
    assert len(info.value.problems) == 3


def test_missing_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="nope.yaml: file not found"):
        load_config(tmp_path / "nope.yaml")


def test_empty_file_gives_defaults(tmp_path: Path) -> None:
    cfg = load_config(_write(tmp_path, ""))
    assert isinstance(cfg, RobotConfig) and cfg.loop.rate == 20.0


def test_overrides_are_validated_like_the_file() -> None:
    cfg = load_config(REPO / "configs/sim.yaml", ["loop.rate=25", "camera.width=160", "sim.seed=7"])
    assert (cfg.loop.rate, cfg.camera.width, cfg.sim.seed) == (25.0, 160, 7)
    with pytest.raises(ConfigError, match="loop.rate: got 'quick', expected a number"):
        load_config(REPO / "configs/sim.yaml", ["loop.rate=quick"])
    with pytest.raises(ConfigError, match="loop.rtae: unknown key"):
        load_config(REPO / "configs/sim.yaml", ["loop.rtae=25"])
    with pytest.raises(ConfigError, match="expected path.to.key=value"):
        load_config(REPO / "configs/sim.yaml", ["loop.rate"])


def test_every_shipped_config_is_valid() -> None:
    for path in sorted((REPO / "configs").glob("*.yaml")):
        cfg = load_config(path)
        assert cfg.source == str(path)


def test_cli_reports_without_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = _write(tmp_path, "loop:\n  rate: fast\n")
    assert main(["check", str(bad), "--no-open"]) == 2
    err = capsys.readouterr().err
    assert "loop.rate: got 'fast', expected a number" in err
    assert "Traceback" not in err


def test_cli_set_on_every_command_is_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(REPO / "configs/sim.yaml"), "--no-open", "--set", "camera.fps=0"]) == 2
    assert "camera.fps: 0.0 is out of range" in capsys.readouterr().err
    assert main(["run", str(REPO / "configs/sim.yaml"), "--set", "loop.bogus=1"]) == 2
    assert "loop.bogus: unknown key" in capsys.readouterr().err


def test_check_prints_resolved_config(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(REPO / "configs/sim.yaml"), "--no-open", "--set", "loop.rate=30"]) == 0
    out = capsys.readouterr().out
    assert "valid" in out and "rate: 30.0" in out and "camera_timeout" in out
