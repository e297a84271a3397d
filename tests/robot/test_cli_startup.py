"""Start-up (issue 14 item 6): `--help` imports no heavy library, extras are named when missing, `--version`.

Speed is never asserted on the wall clock here (bench/bench_startup.py
measures it); what is asserted is the cause of a slow start: which modules a
command has imported by the time its arguments are parsed. Each case runs in
a fresh interpreter, since one process's sys.modules is shared by every test.
A missing extra is made missing for real in that interpreter: an import hook
refuses the library the way an uninstalled one is refused
(ModuleNotFoundError naming it), so the program's own import paths run.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from importlib import metadata
from pathlib import Path

import pytest

from robot.cli import COMMANDS, FAKE_SERVERS, main

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("cv2", "numpy", "pymavlink", "scipy", "control", "matplotlib")

_PRELUDE = """
import json, sys
BLOCKED = set(json.loads(sys.argv[1]))
class _Missing:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None
sys.meta_path.insert(0, _Missing())
from robot.cli import main
code = main(json.loads(sys.argv[2]))
print("MODULES " + json.dumps(sorted(sys.modules)), file=sys.stderr)
sys.exit(code)
"""


def robot(argv: list[str], blocked: tuple[str, ...] = (), cwd: Path = ROOT, timeout: float = 180) -> tuple[int, str, str, set[str]]:
    """Run `robot ARGV` in a fresh interpreter with `blocked` libraries uninstalled: code, stdout, stderr, modules."""
    p = subprocess.run([sys.executable, "-c", _PRELUDE, json.dumps(list(blocked)), json.dumps(argv)],
                       cwd=cwd, capture_output=True, text=True, timeout=timeout)
    err, _, mods = p.stderr.rpartition("MODULES ")
    return p.returncode, p.stdout, err, set(json.loads(mods)) if mods else set()


def _tops(modules: set[str]) -> set[str]:
    return {m.split(".")[0] for m in modules}


HELP_CASES = [["--help"], ["--version"]] + [[name, "--help"] for name, _, _ in COMMANDS] \
    + [["fake", device, "--help"] for device in FAKE_SERVERS]


@pytest.mark.parametrize("argv", HELP_CASES, ids=" ".join)
def test_help_imports_no_heavy_library(argv: list[str]) -> None:
    code, out, err, modules = robot(argv)
    assert code == 0, err
    assert "usage: robot" in out or out.startswith("robot ")
    assert not _tops(modules) & set(HEAVY), sorted(_tops(modules) & set(HEAVY))
    assert not {"vision", "behaviours", "drivers"} & _tops(modules)
    fakes = {m for m in modules if m.startswith("fakes")}
    if argv[0] == "fake" and len(argv) == 3:  # that device's own options, nothing of the other fakes
        device = FAKE_SERVERS[argv[1]].split(".")[1]
        assert fakes and all(m in ("fakes", "fakes.kinematics") or m.startswith(f"fakes.{device}") for m in fakes), fakes
    else:
        assert not fakes, sorted(fakes)


def test_version_is_the_installed_distributions(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--version"]) == 0
    out = capsys.readouterr().out.strip()
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert out == f"robot {metadata.version(pyproject['name'])}" == f"robot {pyproject['version']}"


def test_every_option_is_declared_when_the_parser_is_built_whole() -> None:
    from robot.cli import build_parser

    lazy, whole = build_parser(lazy=True), build_parser()
    sub = next(a for a in whole._actions if a.dest == "command")
    assert any(a.dest == "world" for a in sub.choices["run"]._actions)
    fake = next(a for a in sub.choices["fake"]._actions if a.dest == "device")
    assert any(a.dest == "model" for a in fake.choices["visca"]._actions)
    lazy_run = next(a for a in lazy._actions if a.dest == "command").choices["run"]
    assert not any(a.dest == "world" for a in lazy_run._actions)  # declared only when `run` is chosen


def test_a_lazily_declared_option_is_still_bounds_checked() -> None:
    code, _, err, _ = robot(["fake", "visca", "--udp", "99999"])
    assert code == 2 and "--udp" in err and "out of range" in err and "Traceback" not in err


def test_the_extras_are_out_of_the_core_and_all_in_test() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    core = " ".join(project["dependencies"])
    extras = project["optional-dependencies"]
    assert "control" not in core and "pymavlink" not in core and "scipy" in core
    assert extras["tune"] == ["control>=0.10"] and extras["mavlink"] == ["pymavlink>=2.4.40"]
    test = set(extras["test"])
    for name, reqs in extras.items():
        if name not in ("test", "realsense"):  # pyrealsense2 has no wheels for most machines; its test skips
            assert set(reqs) <= test, f"extra {name}: {sorted(set(reqs) - test)} not in the test extra"


def test_tune_without_python_control_names_the_extra() -> None:
    code, out, err, _ = robot(["tune", "configs/sim.yaml"], blocked=("control",))
    assert code == 2, err
    assert "robot tune needs the `tune` extra (control is not installed)" in err
    assert "pip install" in err and "[tune]" in err and "Traceback" not in err


def test_a_pwm_robot_without_pymavlink_names_the_key_and_the_extra() -> None:
    code, _, err, _ = robot(["run", "configs/pwm.yaml", "--set", "fake=true", "--duration", "1", "--no-status"],
                            blocked=("pymavlink",))
    assert code == 2, err
    assert "base.type: mavlink-pwm needs the `mavlink` extra (pymavlink is not installed)" in err
    assert "[mavlink]" in err and "Traceback" not in err


def test_the_fake_board_without_pymavlink_names_the_extra() -> None:
    code, _, err, _ = robot(["fake", "mavlink-pwm", "--pty"], blocked=("pymavlink",))
    assert code == 2 and "robot fake mavlink-pwm needs the `mavlink` extra" in err and "Traceback" not in err


@pytest.mark.slow  # robot run of the whole robot in a subprocess
def test_the_core_runs_and_checks_without_either_extra() -> None:
    code, out, err, modules = robot(["run", "--duration", "1", "--no-status"], blocked=("pymavlink", "control"))
    assert code == 0, err
    assert "exit: duration" in out
    assert not {"pymavlink", "control"} & _tops(modules)
    code, out, err, _ = robot(["check", "configs/pwm.yaml", "--no-open"], blocked=("pymavlink", "control"))
    assert code == 0 and ": valid" in out, err
