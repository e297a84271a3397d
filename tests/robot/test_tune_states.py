"""`robot tune` models every loop of every shipped config; `robot states` prints the machine."""

from __future__ import annotations

from pathlib import Path

import pytest

from robot.cli import main
from robot.config import load_config
from robot.tune import analyse_config, per_tick_pid, _delay, _tf, analyse
from behaviours.pid import PidGains

REPO = Path(__file__).resolve().parents[2]
CONFIGS = sorted((REPO / "configs").glob("*.yaml"))


@pytest.mark.parametrize("path", CONFIGS, ids=[p.stem for p in CONFIGS])
def test_every_shipped_config_is_stable_with_45_degrees_phase_margin(path: Path) -> None:
    cfg = load_config(path)
    reports = analyse_config(cfg)
    assert reports
    for r in reports:
        assert r.stable, f"{path.name}: {r.name} unstable"
        assert r.phase_margin_deg >= 45.0, f"{path.name}: {r.name} has {r.phase_margin_deg:.1f} deg"
        assert r.gain_margin_db > 3.0


def test_the_model_can_fail() -> None:
    """A loop with far too much gain for its delay is reported unstable (the check is not a rubber stamp)."""
    dt = 0.05
    head = _tf([1.0], [1.0, -1.0], dt) * _delay(dt, 2)
    r = analyse("pan", per_tick_pid(PidGains(kp=1.5, ki=0.5, kd=0.5), dt) * head, dt, 2)
    assert not r.stable


def test_tune_prints_margins(capsys) -> None:
    assert main(["tune", str(REPO / "configs/sim.yaml")]) == 0
    out = capsys.readouterr().out
    assert "base turn" in out and "distance" in out and "PM deg" in out


def test_states_prints_every_transition(capsys) -> None:
    assert main(["states", str(REPO / "configs/sim.yaml")]) == 0
    out = capsys.readouterr().out
    for edge in ("search --target_found--> centre", "centre --centred--> follow",
                 "follow --target_lost--> reacquire", "reacquire --give_up--> search",
                 "follow --obstacle--> wait_on_obstacle"):
        assert edge in out
    assert main(["states", str(REPO / "configs/sim.yaml"), "--format", "dot"]) == 0
    assert "digraph" in capsys.readouterr().out


def test_tune_of_a_navigate_config_says_it_models_follow_only() -> None:
    """`navigate` closes no PID loop of follow's; tuning it is a clear config error, not an AttributeError."""
    from core.errors import ConfigError
    cfg = load_config(REPO / "configs" / "pioneer.yaml", ["behaviour={type: navigate}",
                                                         "network.config=configs/network/building.yaml",
                                                         "network.robot=r1"])
    with pytest.raises(ConfigError, match="behaviour.type: navigate: robot tune analyses the follow"):
        analyse_config(cfg)
