"""The shipped configs' search turns faster than a target can circle the robot.

Why: a search that turns round at 0.62 rad/s (seed 001) never catches up with a target walking round the
robot at the base's top speed a metre off (0.6-0.7 rad/s): random worlds spent 10-15 s turning after one.
The drawn targets move at up to the base's top speed, so the turn must outrun that with margin.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from robot.config import load_config

# sim.yaml keeps seed 001's 0.62 rad/s: its 1.2 rad/s search found the ball while turning too fast to stop on it
# (random world 9 of --seed 1: a blurred first sighting ranged at 12 m, lost, 9 s more of search) and took
# sim's median share from 0.79 to 0.77; the Kobuki and PWM bases, whose targets circled them, keep the faster turn
CONFIGS = ["kobuki.yaml", "pioneer.yaml", "pwm.yaml"]


def _search_turn_rate(cfg) -> float:
    sc = cfg.behaviour.search
    if sc.mode == "rotate":
        return sc.rate
    if sc.mode == "circle":
        return sc.circle_speed / sc.circle_radius
    import math
    return math.radians(sc.sweep_rate_deg)  # the head sweeps first


@pytest.mark.parametrize("name", CONFIGS)
def test_the_search_outruns_a_target_circling_at_the_base_top_speed(name: str) -> None:
    cfg = load_config(str(Path(__file__).resolve().parents[2] / "configs" / name))
    if getattr(cfg.behaviour, "type", None) != "follow":
        pytest.skip("not a follower")
    top = getattr(cfg.base, "max_v", None) or getattr(cfg.base, "max_speed", None)
    circling = top / cfg.behaviour.distance  # rad/s round the robot at the set distance
    assert _search_turn_rate(cfg) >= 1.5 * circling, (name, _search_turn_rate(cfg), circling)
