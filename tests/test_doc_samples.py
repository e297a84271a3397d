"""Every `$ robot ...` sample in the README and docs/ is run and its shown output compared with the real one.

The convention is in tests/doc_samples.py and docs/readme/writing-docs.md.
Running the samples (CLI runs in subprocesses) is marked slow; checking the convention is not.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from robot.cli import build_parser
from tests.doc_samples import ROOT, Sample, matches, parse_console, samples, sh_commands

ROBOT = Path(sys.executable).parent / "robot"


def _param(s: Sample):
    return pytest.param(s, id=s.id, marks=[pytest.mark.slow])  # every sample is a CLI run in a subprocess


SAMPLES = samples()


def test_the_docs_have_console_samples_to_run() -> None:
    assert len(SAMPLES) >= 8
    assert {s.path.name for s in SAMPLES} >= {"bench-commands.md", "commands.md", "behaviour.md"}


@pytest.mark.parametrize("sample", [_param(s) for s in SAMPLES])
def test_console_sample_matches_the_program(sample: Sample, tmp_path: Path) -> None:
    for name in ("configs", "worlds"):
        (tmp_path / name).symlink_to(ROOT / name)
    env = {**os.environ, "COLUMNS": "100", "PYTHONUNBUFFERED": "1"}
    for c in sample.commands:
        proc = subprocess.run([str(ROBOT), *c.argv[1:]], cwd=tmp_path, env=env, stdin=subprocess.DEVNULL,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=600)
        shown = "\n".join(c.expected)
        assert proc.returncode == c.status, f"{sample.id}: `{' '.join(c.argv)}` exited {proc.returncode}\n{proc.stdout}"
        assert matches(c.expected, proc.stdout), (
            f"{sample.id}: `{' '.join(c.argv)}` printed\n{proc.stdout}\n--- the docs show ---\n{shown}")


def test_every_robot_line_in_an_sh_block_parses() -> None:
    """Commands shown without output (hardware, long runs) still name real subcommands and flags."""
    lines = sh_commands()
    assert len(lines) > 30
    parser = build_parser()
    bad = []
    for where, argv in lines:
        try:
            parser.parse_args(argv)
        except SystemExit:
            bad.append(f"{where}: robot {' '.join(argv)}")
    assert not bad, "\n".join(bad)


def test_elision_convention() -> None:
    assert matches(["a", "...", "d"], "a\nb\nc\nd\n")
    assert matches(["a", "...", "d"], "a\nd")
    assert matches(["took ... s"], "took 1.25 s")
    assert matches(["x  "], "x")
    assert not matches(["a", "d"], "a\nb\nd")
    assert not matches(["took ... s"], "took 1\n2 s")  # inline ... stays within its line
    assert not matches(["a"], "a\nb")  # nothing unshown may follow
    assert not matches(["exit: duration"], "exit: camera-stale")


def test_console_blocks_are_parsed_by_the_convention() -> None:
    cmds = parse_console("$ robot check \\\n    --no-open\nok\n\n[exit 2]\n$ robot states\nsearch\n", "t")
    assert [c.argv for c in cmds] == [["robot", "check", "--no-open"], ["robot", "states"]]
    assert (cmds[0].expected, cmds[0].status) == (["ok"], 2)
    assert (cmds[1].expected, cmds[1].status) == (["search"], 0)
    with pytest.raises(ValueError, match="only `robot` commands"):
        parse_console("$ ls\n", "t")
    with pytest.raises(ValueError, match="starts with"):
        parse_console("output first\n$ robot states\n", "t")
