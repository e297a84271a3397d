"""`robot scenarios --random N --seed S`: worlds drawn from the stated distributions, run closed loop, summarised."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fakes.paths import ScriptedPath
from fakes.world_file import load_world, world_from_dict
from robot.cli import main
from robot.config import load_config
from robot.scenarios import METRICS, Draw, distribution, draw_world, platform_draw

REPO = Path(__file__).resolve().parents[2]
BALL = Draw({"shape": "ball", "colour": [220, 30, 30], "size": 0.2}, 0.6)
PERSON = Draw({"shape": "person", "colour": [200, 40, 40], "size": 0.45, "stature": 1.7}, 0.6)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31), person=st.booleans())
def test_every_drawn_world_is_a_valid_world_file_within_the_stated_ranges(seed: int, person: bool) -> None:
    draw = PERSON if person else BALL
    w = draw_world(seed, draw, 40.0)
    spec = world_from_dict(w)  # only documented keys, each in range
    t = spec.targets[0]
    assert t.shape == draw.target["shape"] and list(t.colour) == draw.target["colour"]
    assert 0.1 <= t.path.speed <= draw.top_speed
    assert 2 <= len(t.path.waypoints) <= 6  # 3-6 drawn; a leg that finds no room inside the walls is dropped
    assert 0.4 <= spec.lighting.brightness <= 1.5
    assert 1.0 <= spec.camera_noise.sigma <= 8.0
    assert len(spec.occluders) <= 3 and len(spec.distractors) <= 6
    for o in spec.occluders:
        assert 0.5 <= o.disappear_at - o.appear_at <= 3.0
        assert o.appear_at > t.path.start_delay  # while the target moves
    assert w == draw_world(seed, draw, 40.0)  # a pure function of its seed: replayable


def test_paths_turn_sharply() -> None:
    turns = []
    for seed in range(30):
        pts = draw_world(seed, BALL, 40.0)["targets"][0]["path"]["waypoints"]
        for a, b, c in zip(pts, pts[1:], pts[2:]):
            h1 = math.atan2(b[1] - a[1], b[0] - a[0])
            h2 = math.atan2(c[1] - b[1], c[0] - b[0])
            turns.append(abs(math.degrees(math.remainder(h2 - h1, 2 * math.pi))))
    assert turns and min(turns) >= 59.0 and max(turns) <= 151.0


def test_some_worlds_have_a_same_coloured_twin_and_near_target_hues() -> None:
    twins = near = 0
    for seed in range(60):
        for d in draw_world(seed, BALL, 40.0)["distractors"]:
            if d["colour"] == BALL.target["colour"]:
                twins += 1
            elif d["colour"][0] > 150 and d["colour"][1] < 120 and d["colour"][2] < 120:
                near += 1
    assert twins >= 5 and near >= 5


def test_the_occluder_hides_the_target_track_when_it_appears() -> None:
    for seed in range(40):
        w = draw_world(seed, BALL, 40.0)
        path = world_from_dict(w).targets[0].path
        for o in w["occluders"]:
            x, y, _ = ScriptedPath(path).at(o["appear_at"])
            assert math.hypot(o["x"] - x, o["y"] - y) < 0.6  # across the track, just behind the target


def test_platform_draw_copies_the_configs_own_target_and_top_speed() -> None:
    d = platform_draw(load_config(REPO / "configs" / "pwm.yaml", ["fake=true"]))
    person = load_world(REPO / "worlds" / "person.yaml").targets[0]
    assert d.target["shape"] == "person" and d.target["colour"] == list(person.colour)
    assert d.top_speed == load_config(REPO / "configs" / "pwm.yaml").base.max_v


def test_distribution_names_the_worst_world_by_its_seed() -> None:
    rows = [{"seed": s, "within_tolerance_share": v, "longest_loss_s": l, "times_lost": 0, "time_to_acquire_s": a,
             "distance_error_m.median": 0.1, "bearing_error_deg.median": 1.0}
            for s, v, l, a in ((5, 0.9, 0.5, 1.0), (6, 0.4, 4.0, None), (7, 0.8, 1.0, 2.0))]
    d = distribution(rows)
    assert d["within_tolerance_share"]["worst"] == 0.4 and d["within_tolerance_share"]["worst_seed"] == 6
    assert d["within_tolerance_share"]["median"] == 0.8
    assert d["longest_loss_s"]["worst_seed"] == 6
    assert d["time_to_acquire_s"]["worst"] == 2.0  # the never-acquired world is listed apart


@pytest.mark.slow  # whole-robot runs in drawn worlds
def test_short_random_run_prints_the_table_and_json_and_replays_a_world(tmp_path: Path, capsys) -> None:
    out = tmp_path / "s.json"
    code = main(["scenarios", str(REPO / "configs" / "sim.yaml"), "--random", "2", "--seed", "7",
                 "--duration", "6", "--jobs", "2", "--json", str(out), "--keep-worlds", str(tmp_path / "w")])
    assert code == 0
    text = capsys.readouterr().out
    assert "within_tolerance_share" in text and "--random 1 --seed" in text
    rep = json.loads(out.read_text())
    assert rep["worlds"] == 2 and rep["seed"] == 7 and [r["seed"] for r in rep["runs"]] == [7, 8]
    assert set(rep["metrics"]) == {k for k, _ in METRICS}
    assert {"median", "p10", "p90", "worst", "worst_seed"} <= set(rep["metrics"]["within_tolerance_share"])
    assert all(r["exit_reason"] == "duration" for r in rep["runs"])
    assert (tmp_path / "w" / "world-8.yaml").exists()
    load_world(tmp_path / "w" / "world-8.yaml")
    # world 8 of seed 7 is `--random 1 --seed 8`, figure for figure
    out1 = tmp_path / "one.json"
    assert main(["scenarios", str(REPO / "configs" / "sim.yaml"), "--random", "1", "--seed", "8",
                 "--duration", "6", "--json", str(out1)]) == 0
    again = json.loads(out1.read_text())["runs"][0]
    first = rep["runs"][1]
    for k, _ in METRICS:
        assert again[k] == first[k], k


def test_bad_count_is_a_clear_error(capsys) -> None:
    assert main(["scenarios", "--random", "0"]) == 2
    assert "argument --random: '0' is out of range: expected an integer >= 1" in capsys.readouterr().err
