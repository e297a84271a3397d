"""`robot check` on every platform: identity and one reading of each sensor, nothing moved; clear port errors."""

from __future__ import annotations

import io
import re

import pytest

from fakes.p2os.firmware import FakeP2OSConfig
from robot.assemble import build_robot
from robot.check import check_robot
from robot.cli import main
from robot.config import load_config
from tests.robot.bench_rig import CONFIGS, TcpFake, body_pose

# What each platform's check must say: identity lines of its devices, and the sensor lines it must read.
EXPECTED = {
    "pioneer": (["robot name", "class", "subclass", "firmware", "serial number",  # P2OS SYNC2 + CONFIG
                 "model", "firmware"],                                             # VISCA head
                [r"bumpers: 10, all clear", r"ranges \(16\):", r"battery: \d+\.\d V", r"head: pan [+-]\d",
                 r"camera: frame 160x120"]),
    "kobuki": (["hardware version", "firmware version", "unique id"],
               [r"bumpers: 3, all clear", r"cliffs: 3, all clear", r"wheel drops: 2, all clear",
                r"battery: \d+\.\d V", r"camera: frame 424x240, depth 424x240 \(centre \d+\.\d\d m\)"]),
    "pwm": (["autopilot", "type"],
            [r"ranges \(3\):", r"battery: \d+\.\d V", r"camera: frame 320x240"]),
    "sim": (["model"], [r"bumpers: 3", r"ranges \(4\):", r"camera: frame 320x240"]),
}


def _identity(text: str) -> dict[str, list[str]]:
    """'  key: value' lines under each device heading of the devices section."""
    section = text.split("# devices", 1)[1].split("# one reading", 1)[0]
    lines: dict[str, list[str]] = {}
    for m in re.finditer(r"^  ([a-z][a-z ]*): (.+)$", section, re.M):
        lines.setdefault(m.group(1), []).append(m.group(2).strip())
    return lines


@pytest.mark.parametrize("platform", sorted(EXPECTED))
def test_check_identifies_and_reads_every_device_without_moving(platform: str) -> None:
    cfg = load_config(CONFIGS[platform], ["fake=true"])
    robot = build_robot(cfg)
    out = io.StringIO()
    pose0 = body_pose(robot.world)
    head0 = (robot.world.head.pan, robot.world.head.tilt)
    with robot:
        code = check_robot(robot, out)
    text = out.getvalue()
    assert code == 0, text
    ident = _identity(text)
    keys, readings = EXPECTED[platform]
    for k in keys:
        assert ident.get(k) and all(ident[k]), f"{platform}: no {k!r} line in\n{text}"
    for pattern in readings:
        assert re.search(pattern, text), f"{platform}: no {pattern!r} in\n{text}"
    assert body_pose(robot.world) == pose0, "robot check moved the base"
    assert (robot.world.head.pan, robot.world.head.tilt) == head0, "robot check moved the head"


def test_check_names_what_each_firmware_said() -> None:
    """The P2OS identity is the fake's own SYNC2/CONFIG answer, the MAVLink numbers are named."""
    fake = FakeP2OSConfig()
    cfg = load_config(CONFIGS["pioneer"], ["fake=true"])
    out = io.StringIO()
    with build_robot(cfg) as robot:
        check_robot(robot, out)
    ident = _identity(out.getvalue())
    assert ident["robot name"] == [fake.name]
    assert ident["subclass"] == [cfg.base.model]  # make_fake plays the configured model
    cfg = load_config(CONFIGS["pwm"], ["fake=true"])
    out = io.StringIO()
    with build_robot(cfg) as robot:
        check_robot(robot, out)
    ident = _identity(out.getvalue())
    assert re.fullmatch(r"MAV_AUTOPILOT_\w+ \(\d+\)", ident["autopilot"][0])
    assert re.fullmatch(r"MAV_TYPE_\w+ \(\d+\)", ident["type"][0])


def test_check_cli_prints_config_then_devices(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", CONFIGS["kobuki"], "--set", "fake=true"]) == 0
    out = capsys.readouterr().out
    assert out.index(": valid") < out.index("# devices") < out.index("# one reading")
    assert main(["check", CONFIGS["kobuki"], "--no-open"]) == 0
    assert "# devices" not in capsys.readouterr().out


@pytest.mark.parametrize("port, says", [("/dev/ttyBENCH_NOPE", "no such device"),
                                        ("socket://127.0.0.1:1", "connection refused")])
def test_check_on_a_missing_port_is_one_clear_error(port: str, says: str, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["check", CONFIGS["pioneer"], "--set", f"base.port={port}", "--set", "camera.fake=true",
                 "--set", "pantilt.fake=true"])
    err = capsys.readouterr().err
    assert code == 2
    assert port in err and says in err
    assert "Traceback" not in err


def test_check_mixed_real_base_over_tcp_with_simulated_camera_and_head() -> None:
    """A real P2OS driver against the standalone TCP fake (as against MobileSim), camera and head simulated."""
    with TcpFake("tcp-bench-bot") as fake:
        cfg = load_config(CONFIGS["pioneer"], [f"base.port={fake.address}", "camera.fake=true", "pantilt.fake=true"])
        robot = build_robot(cfg)
        assert not robot.clock.simulated and robot.runner.realtime  # real timeouts for the real driver
        out = io.StringIO()
        t0 = robot.clock.now()
        with robot:
            code = check_robot(robot, out)
        assert robot.clock.now() - t0 < 10.0
        text = out.getvalue()
        assert code == 0, text
        ident = _identity(text)
        assert ident["robot name"] == ["tcp-bench-bot"]
        assert re.search(r"camera: frame 160x120", text) and re.search(r"ranges \(16\):", text)
        assert "real time, with simulated devices" in text
        # the fake plays a P3-DX while the config forces P2-DX parameters: said plainly, as odometry would be off
        assert re.search(r"WARNING: the robot says it is a p3dx-sh but base.model forces the p2dx", text), text
        world = fake.cores[-1].world
        assert (world.body.x, world.body.y) == (0.0, 0.0)  # nothing moved the robot's own (server) world


def test_check_does_not_arm_or_change_the_mode_of_a_mavlink_board(capsys: pytest.CaptureFixture[str],
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """`robot check` promises to command nothing: no arming, no mode change, no disarm (issue 10)."""
    from robot import check as check_mod

    built = []
    real_build = check_mod.build_robot

    def keep(cfg, *a, **kw):  # the real build, remembered so the test can read the fake board afterwards
        built.append(real_build(cfg, *a, **kw))
        return built[-1]

    monkeypatch.setattr(check_mod, "build_robot", keep)
    code = check_mod.check(CONFIGS["pwm"], ["fake=true", "camera.fps=5"])
    assert code == 0, capsys.readouterr().out
    (board,) = [lk.core for lk in built[0].runner.links if hasattr(lk.core, "commands")]
    sent = [c for _, c, _, _ in board.commands]
    assert 400 not in sent and 176 not in sent, sent  # COMPONENT_ARM_DISARM, DO_SET_MODE
    assert not board.armed
