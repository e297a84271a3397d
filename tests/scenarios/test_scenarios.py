"""Closed-loop scenarios on every platform, in simulated time, with the real drivers against their byte-level fakes.

Each scenario is a world file under worlds/ run exactly as a user would:
`robot run configs/PLATFORM.yaml --set fake=true --world worlds/NAME.yaml`.
The figures come from the simulated world's ground truth, not from what
the robot believes. The person follower (pwm) runs the person variants of
the worlds; it has no bumper, and the Kobuki has no range sensors, so each
obstacle scenario runs on the platforms that have that sensor.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from robot.cli import main
from robot.config import load_config

pytestmark = pytest.mark.slow  # closed-loop scenarios of every platform

REPO = Path(__file__).resolve().parents[2]
PLATFORMS = ("pioneer", "kobuki", "pwm")
PERSON = {"pwm"}
HAS_BUMPER = {"pioneer", "kobuki"}
HAS_RANGES = {"pioneer", "pwm"}
# how old a reading can be when the robot first hears of it: a Pioneer sonar disc fires once per
# 0.32 s (8 discs per array, 40 ms each: the SonarCycle) and goes out in the next SIP (100 ms);
# Kobuki feedback comes at 50 Hz; DISTANCE_SENSOR is streamed at 10 Hz
SENSOR_PERIOD = {"pioneer": 0.42, "kobuki": 0.02, "pwm": 0.1}


def run(platform: str, scenario: str, tmp_path: Path, *extra: str) -> tuple[int, dict]:
    world = f"person_{scenario}" if platform in PERSON else scenario
    out = tmp_path / f"{platform}-{scenario}.json"
    code = main(["run", str(REPO / "configs" / f"{platform}.yaml"), "--set", "fake=true",
                 "--world", str(REPO / "worlds" / f"{world}.yaml"), "--summary-json", str(out), "--no-status",
                 *extra])
    return code, json.loads(out.read_text())


def period(platform: str) -> float:
    return 1.0 / load_config(REPO / "configs" / f"{platform}.yaml").loop.rate


def changes_to(summary: dict, state: str) -> list[dict]:
    return [c for c in summary["state_changes"] if c["to"] == state]


@pytest.mark.parametrize("platform", PLATFORMS)
def test_rectangular_route_at_walking_pace(platform: str, tmp_path: Path) -> None:
    code, s = run(platform, "rect_route", tmp_path, "--set", "summary.tolerance=0.15")
    assert code == 0 and s["exit_reason"] == "duration"
    assert s["within_tolerance_share"] >= 0.9, s["distance_error_m"]  # within 0.15 m for 90 % of the time
    assert s["bearing_error_deg"]["median"] < 5.0
    assert s["time_to_acquire_s"] is not None


def one_search_turn(platform: str) -> float:
    """How long the platform's search takes to look all the way round."""
    b = load_config(REPO / "configs" / f"{platform}.yaml").behaviour
    sc = b.search
    if sc.mode == "rotate":
        return 2 * math.pi / sc.rate + 1.0
    if sc.mode == "circle":
        return 2 * math.pi * sc.circle_radius / sc.circle_speed + 1.0
    sweep = 3 * sc.sweep_range_deg / sc.sweep_rate_deg  # centre -> one side -> the other
    return sweep + math.radians(sc.body_turn_deg) / sc.rate * (360.0 / sc.body_turn_deg) + 1.0


@pytest.mark.parametrize("platform", PLATFORMS)
def test_target_behind_found_within_one_search_turn(platform: str, tmp_path: Path) -> None:
    code, s = run(platform, "behind", tmp_path)
    assert code == 0
    assert s["time_to_acquire_s"] is not None and s["time_to_acquire_s"] > 1.0  # it really was out of sight
    assert s["time_to_acquire_s"] < one_search_turn(platform)
    assert changes_to(s, "follow")


@pytest.mark.parametrize("platform", PLATFORMS)
def test_one_second_occlusion_reacquired_without_search(platform: str, tmp_path: Path) -> None:
    code, s = run(platform, "occlusion", tmp_path)
    assert code == 0
    assert s["times_lost"] >= 1  # the screen really hid it
    assert s["longest_loss_s"] <= 2.0  # 1 s hidden + re-acquired within 1 s of reappearing
    after = [c for c in s["state_changes"] if c["time"] > s["time_to_acquire_s"]]
    assert "search" not in [c["to"] for c in after]
    assert s["state_changes"][-1]["to"] == "follow"


def _obstacle_checks(platform: str, s: dict, word: str) -> None:
    waits = changes_to(s, "wait_on_obstacle")
    assert waits and word in waits[0]["reason"], s["state_changes"]
    assert 4.0 <= waits[0]["time"] < 14.0
    # stop within one tick of the sensor reporting it (plus the sensor's own report period)
    assert s["stop_latency_s"] is not None
    assert s["stop_latency_s"] <= SENSOR_PERIOD[platform] + period(platform) + 0.02
    resumed = [c for c in s["state_changes"] if c["from"] == "wait_on_obstacle"]
    assert resumed and resumed[-1]["time"] >= 14.0  # waited until the obstacle went
    assert s["state_changes"][-1]["to"] == "follow"
    assert abs(s["final_distance_error_m"]) < 0.25  # and followed on to the target


@pytest.mark.parametrize("platform", sorted(HAS_BUMPER))
def test_obstacle_stops_on_bumper_waits_and_resumes(platform: str, tmp_path: Path) -> None:
    code, s = run(platform, "obstacle_bumper", tmp_path)
    assert code == 0
    _obstacle_checks(platform, s, "bumper")


@pytest.mark.parametrize("platform", sorted(HAS_RANGES))
def test_obstacle_stops_on_range_waits_and_resumes(platform: str, tmp_path: Path) -> None:
    code, s = run(platform, "obstacle_sonar", tmp_path)
    assert code == 0
    _obstacle_checks(platform, s, "range")


@pytest.mark.parametrize("platform", PLATFORMS)
def test_same_coloured_distractor_crossing_keeps_the_target(platform: str, tmp_path: Path) -> None:
    code, s = run(platform, "distractor_crossing", tmp_path)
    assert code == 0 and s["exit_reason"] == "duration"
    assert s["bearing_error_deg"]["p95"] < 10.0  # bearing to the ORIGINAL target (ground truth)
    assert s["within_tolerance_share"] >= 0.7
    assert abs(s["final_distance_error_m"]) < 0.25


@pytest.mark.parametrize("platform", PLATFORMS)
@pytest.mark.parametrize("device,reason", [("camera", "camera-stale"), ("base", "base-stale")])
def test_device_failure_stops_motors_reports_and_exits_non_zero(platform: str, device: str, reason: str,
                                                                tmp_path: Path) -> None:
    code, s = run(platform, f"{device}_failure", tmp_path)
    assert code == 3 and s["exit_reason"] == reason
    cfg = load_config(REPO / "configs" / f"{platform}.yaml")
    limit = cfg.loop.camera_timeout if device == "camera" else cfg.loop.base_timeout
    stop = s["emergency_stops"][0]["time"]
    # noticed when the timeout ran out (counted from the last report, up to one report period before
    # the fault), and stopped in that same tick
    assert 8.0 + limit - SENSOR_PERIOD[platform] - 1e-6 <= stop <= 8.0 + limit + period(platform) + 0.05
    # the world ran on after the stop: the body really halted, within the base's braking time
    assert s["halted_after_s"] is not None and s["halted_after_s"] < 1.5
    assert s["sim_time_s"] == pytest.approx(stop + s["halted_after_s"], abs=period(platform))


@pytest.mark.parametrize("platform", PLATFORMS)
def test_base_cable_pulled_mid_run_is_reported_and_the_firmware_stops_the_motors(platform: str,
                                                                                 tmp_path: Path) -> None:
    code, s = run(platform, "base_cable_pulled", tmp_path)
    assert code == 2 and s["exit_reason"].startswith("error: ")
    assert "cable" in s["exit_reason"] or "port" in s["exit_reason"].lower()
    stop = s["emergency_stops"][0]
    assert 8.0 <= stop["time"] <= 8.0 + period(platform) + 0.05  # noticed at the next tick
    # nothing reaches the base any more: only the firmware's own watchdog stops it (Kobuki 0.5 s,
    # P2OS 2 s, ArduPilot's RC override timeout 3 s), then it brakes
    assert s["halted_after_s"] is not None and s["halted_after_s"] < 4.5
