"""The docs site builds with `mkdocs build --strict` (every link and anchor resolves), and its pages keep up with the program.

The command reference (docs/readme/commands.md) names every command and flag
the parser has; the run summary page (docs/readme/summary.md) every key a run
writes, every exit reason and status.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from robot.cli import build_parser, main

ROOT = Path(__file__).resolve().parent.parent
COMMANDS = (ROOT / "docs/readme/commands.md").read_text()
SUMMARY = (ROOT / "docs/readme/summary.md").read_text()


def test_the_site_builds_strictly(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(ROOT / "mkdocs.yml"),
                           "-d", str(tmp_path / "site")], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "site/index.html").is_file()
    assert (tmp_path / "site/reference/config/index.html").is_file()


def _nav_pages(nav) -> list[str]:
    out = []
    for item in nav:
        value = next(iter(item.values())) if isinstance(item, dict) else item
        out.extend(_nav_pages(value) if isinstance(value, list) else [value])
    return out


def test_every_nav_entry_is_a_page_and_the_readme_pages_are_in_the_nav() -> None:
    """A page under docs/ that is in no nav section is reachable only by links: list it (one line)."""
    cfg = yaml.safe_load((ROOT / "mkdocs.yml").read_text())
    pages = _nav_pages(cfg["nav"])
    assert all((ROOT / "docs" / p).is_file() for p in pages), [p for p in pages if not (ROOT / "docs" / p).is_file()]
    assert {"index.md", "design.md", "reference/config.md", "reference/world.md"} <= set(pages)


def _parser_flags(parser: argparse.ArgumentParser, name: str) -> list[tuple[str, str]]:
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub, p in action.choices.items():
                out.append((f"{name} {sub}", ""))
                out.extend(_parser_flags(p, f"{name} {sub}"))
        else:
            for opt in action.option_strings:
                if opt not in ("-h", "--help"):
                    out.append((name, opt))
    return out


def test_every_command_and_flag_is_documented() -> None:
    missing = []
    for command, flag in _parser_flags(build_parser(), "robot"):
        if not flag:
            if f"`{command}" not in COMMANDS and f"{command} " not in COMMANDS:
                missing.append(command)
        elif f"`{flag}" not in COMMANDS and f"{flag} " not in COMMANDS:
            missing.append(f"{command} {flag}")
    assert not missing, "not in docs/readme/commands.md: " + ", ".join(missing)


def _flatten(value, prefix: str = "") -> list[str]:
    keys = []
    if isinstance(value, dict):
        for k, v in value.items():
            path = f"{prefix}.{k}" if prefix else k
            keys.append(path)
            keys.extend(_flatten(v, path))
    elif isinstance(value, list):
        for item in value:
            keys.extend(_flatten(item, f"{prefix}[]"))
    return keys


@pytest.mark.slow  # a whole run of the default robot
def test_every_summary_key_a_run_writes_is_documented(tmp_path: Path) -> None:
    out = tmp_path / "summary.json"
    code = main(["run", "--duration", "2", "--no-status", "--summary-json", str(out)])
    assert code == 0
    summary = json.loads(out.read_text())
    documented = set(re.findall(r"^\| `([^`]+)` \|", SUMMARY, re.M))
    keys = set(_flatten(summary))
    assert {"time_to_acquire_s", "distance_error_m.p95", "exit_reason", "ticks"} <= keys
    assert not keys - documented, f"summary keys missing from docs/readme/summary.md: {sorted(keys - documented)}"


def test_summary_exit_reasons_and_exit_codes_are_documented() -> None:
    for reason in ("duration", "interrupted", "camera-stale", "base-stale", "overrun", "error: "):
        assert f"`{reason}" in SUMMARY, reason
    for code in ("0", "2", "3", "130"):
        assert re.search(rf"^\| {code} \|", COMMANDS, re.M), code
