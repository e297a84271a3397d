"""Every subcommand, fed bad arguments and bad files: one message, exit 2, never a traceback (issue 14).

Run in-process through `robot.cli.main(argv)` (fast), with a few real
subprocesses for what only a process shows (a closed pipe, a port in use).
"""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from robot.cli import main

ROOT = Path(__file__).resolve().parents[2]
SIM = str(ROOT / "configs" / "sim.yaml")

# (subcommand's fixed arguments, where the bad value or file goes): every subcommand robot/cli.py defines
COMMANDS = {
    "run": ["run", "{file}", "--no-status", "--duration", "0.1"],
    "scenarios": ["scenarios", "{file}", "--random", "1", "--duration", "0.1"],
    "check": ["check", "{file}", "--no-open"],
    "drive": ["drive", "{file}", "--forward", "0.1"],
    "track": ["track", "{file}"],
    "colours": ["colours", "{file}", "--box", "1,1,4,4"],
    "states": ["states", "{file}"],
    "tune": ["tune", "{file}"],
    "replay": ["replay", "{file}"],
    "snapshot": ["snapshot", "{file}", "--out", "{tmp}/x.png"],
    "plot": ["plot", "{file}", "--out", "{tmp}/x.png"],
    "teleop": ["teleop", "{file}", "--duration", "0.1"],
    "overhead": ["overhead", "{file}", "--duration", "0.1"],
    "network": ["network", "{file}", "--duration", "0.1"],
}

# (argv, words the one message must contain): bad numbers, unwritable outputs, bad devices
BAD_ARGS = [
    (["run", "--duration", "0"], "--duration"), (["run", "--duration", "-5"], "--duration"),
    (["run", "--duration", "nan"], "--duration"), (["run", "--seed", "-1"], "--seed"),
    (["run", "--summary-json", "/no/such/folder/s.json"], "/no/such/folder does not exist"),
    (["run", "--record", "/no/such/folder/r.mcap"], "--record"),
    (["run", "--log-file", "/no/such/folder/log.txt"], "--log-file"),
    (["scenarios", "--random", "0"], "--random"), (["scenarios", "--random", "2", "--jobs", "0"], "--jobs"),
    (["scenarios", "--random", "1", "--json", "/no/such/folder/j.json"], "--json"),
    (["track", "video.mp4", "--hfov", "0"], "--hfov"), (["track", "video.mp4", "--hfov", "inf"], "--hfov"),
    (["track", "video.mp4", "--out", "/no/such/folder/t.csv"], "--out"),
    (["states", "--format", "dot", "--out", "/no/such/folder/s.dot"], "--out"),
    (["snapshot", "--out", "/no/such/folder/s.png", "--timeout", "1"], "--out"),
    (["snapshot", "--out", "x.png", "--timeout", "-1"], "--timeout"),
    (["drive", "--forward", "nan"], "--forward"), (["drive", "--turn", "30", "--speed", "0"], "--speed"),
    (["teleop", "--duration", "-1"], "--duration"), (["teleop", "--turn", "0"], "--turn"),
    (["fake"], "name a device"), (["fake", "p2os", "--tcp", "99999"], "--tcp"),
    (["fake", "kobuki", "--udp", "-1"], "--udp"), (["fake", "visca", "--tcp", "70000"], "--tcp"),
    (["fake", "mavlink-pwm", "--sysid", "0", "--pty"], "--sysid"),
    (["plot", "missing.mcap", "--out", "/no/such/folder/p.png"], "--out"),
    (["replay", "missing.mcap", "--summary-json", "/no/such/folder/r.json"], "--summary-json"),
]


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(argv)
    return code, capsys.readouterr().err


@pytest.mark.parametrize("argv, words", BAD_ARGS, ids=[" ".join(a) for a, _ in BAD_ARGS])
def test_a_bad_argument_is_one_message_and_exit_2(argv: list[str], words: str,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _run(argv, capsys)
    assert code == 2, err
    assert words in err and "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert words in last or "error" in last, err


def test_outputs_are_checked_before_the_run_starts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A run into a missing folder must fail at once, not after the whole run (no summary printed)."""
    code = main(["run", SIM, "--no-status", "--duration", "5", "--summary-json", str(tmp_path / "no" / "s.json")])
    out, err = capsys.readouterr()
    assert code == 2 and "does not exist" in err and out == ""


_BAD_BYTES = st.one_of(
    st.binary(min_size=1, max_size=64),
    st.sampled_from([b"\x00\xff\xfe\x80", b"base: [", b"base:\n  type: sim\nbase:\n  type: sim\n", b"- 1\n- 2\n",
                     b"base: {type: nope}\n", b"loop: {rate: -1}\n", b"\xef\xbb\xbf: :\n", b"sim: {world: /no/such}\n"]),
    st.text(max_size=40).map(str.encode),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(sorted(COMMANDS)), content=_BAD_BYTES)
def test_every_subcommand_survives_a_generated_bad_file(command: str, content: bytes, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    """Property: whatever bytes the file holds, a command ends with a status and no traceback."""
    f = tmp_path / "input.yaml"
    f.write_bytes(content)
    argv = [a.format(file=f, tmp=tmp_path) for a in COMMANDS[command]]
    code, err = _run(argv, capsys)
    assert "Traceback" not in err, err
    assert isinstance(code, int)
    if code != 0:
        assert code == 2, (argv, content, err)
        assert err.strip(), "a failure says why"


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(command=st.sampled_from(["run", "teleop", "snapshot", "scenarios", "track", "drive", "fake p2os",
                                "overhead", "network"]),
       option=st.sampled_from(["--duration", "--seed", "--timeout", "--jobs", "--hfov", "--speed", "--tcp"]),
       value=st.one_of(st.sampled_from(["nan", "inf", "-inf", "-1", "0", "1e400", "99999", "", "x", "0x10"]),
                       st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers().map(str)))
def test_generated_numbers_are_refused_or_accepted_but_never_crash(command: str, option: str, value: str,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """Property: a number option never lets a traceback through; refusals are exit 2 naming the option."""
    if command == "fake p2os" and option == "--tcp":
        # a port in range is a good argument: the fake would serve on it until killed
        assume(not (value.strip().lstrip("+-").isdigit() and 0 <= int(value) <= 65535))
    argv = command.split() + [option, value]
    if command in ("run", "teleop", "snapshot", "scenarios", "drive", "overhead", "network"):
        argv += ["/no/such/config.yaml"]  # stop right after parsing: the config is not found
    if command == "track":
        argv += ["/no/such/video.mp4"]
    code, err = _run(argv, capsys)
    assert "Traceback" not in err and code == 2, (argv, err)


def test_a_fake_on_a_port_in_use_is_one_message(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as tcp, socket.socket(type=socket.SOCK_DGRAM) as udp:
        tcp.bind(("127.0.0.1", 0))
        tcp.listen()
        udp.bind(("127.0.0.1", 0))
        t, u = tcp.getsockname()[1], udp.getsockname()[1]
        for argv in (["fake", "p2os", "--tcp", str(t)], ["fake", "kobuki", "--tcp", str(t)],
                     ["fake", "visca", "--tcp", str(t)], ["fake", "mavlink-pwm", "--udp", str(u)]):
            code, err = _run(argv, capsys)
            assert code == 2 and "already in use" in err and f":{t if '--tcp' in argv else u}" in err, err
            assert len(err.strip().splitlines()) == 1, err


def test_output_piped_into_head_is_not_a_traceback() -> None:
    """A real pipe closed early (`robot check | head`): no BrokenPipeError on standard error."""
    cmd = (f"{sys.executable} -m robot.cli check {SIM} --no-open | head -c 10 > /dev/null; "
           "echo status=${PIPESTATUS[0]}")
    # a reader that leaves after 10 bytes while the writer still has lines to go
    res = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert "Traceback" not in res.stderr and "BrokenPipe" not in res.stderr, res.stderr
    assert "status=0" in res.stdout


def test_a_real_process_with_a_bad_number_prints_one_usage_error() -> None:
    res = subprocess.run([sys.executable, "-m", "robot.cli", "run", "--duration", "nan"], capture_output=True,
                         text=True, cwd=ROOT, timeout=60)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines()[-1] == "robot run: error: argument --duration: 'nan': expected a finite number"


@settings(max_examples=200, deadline=None)
@given(x=st.integers(-500, 6000), y=st.integers(-500, 6000), w=st.integers(1, 6000), h=st.integers(1, 6000))
def test_an_init_box_is_refused_when_mostly_outside_else_clipped_inside(x: int, y: int, w: int, h: int) -> None:
    """Property: `--init` never starts on a box reaching outside the image, nor on one mostly outside it."""
    from core.errors import ConfigError
    from robot.track import fit_box
    from vision.types import Rect

    box = Rect(x, y, w, h)
    try:
        got = fit_box(box, 320, 240)
    except ConfigError as exc:
        assert "outside the 320x240 first frame" in str(exc)
        assert 2 * box.clip(320, 240).area < box.area
        return
    assert 0 <= got.x and 0 <= got.y and got.x + got.w <= 320 and got.y + got.h <= 240
    assert 2 * got.area >= box.area


def test_init_100_100_5000_5000_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    from robot.track import fit_box
    from vision.types import Rect
    from core.errors import ConfigError

    with pytest.raises(ConfigError, match="more than half of the box lies outside"):
        fit_box(Rect(100, 100, 5000, 5000), 320, 240)
