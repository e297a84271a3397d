"""The README is kept in step with the code: its first commands, config and world keys, CLI flags, summary keys.

Generated parts (the configuration reference and the world-file keys) are
regenerated here and compared with the README's text between the markers;
run `.venv/bin/python -m robot.docs --update README.md` after changing a
config class.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import pytest

from core.schema import describe
from fakes.world_file import WorldSpec
from robot import docs
from robot.cli import build_parser, main
from robot.config import RobotConfig

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()

INSTALL_RUN = "python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/robot run"
INSTALL_TEST = ("python3 -m venv .venv && .venv/bin/pip install -q -e '.[test]' && "
                ".venv/bin/python -m pytest")


def _fenced_blocks(text: str) -> list[str]:
    return [m.group(1).strip() for m in re.finditer(r"^```[^\n]*\n(.*?)^```", text, re.S | re.M)]


def _section(title: str) -> str:
    """The README text from a `## title` heading up to the next `## ` heading."""
    m = re.search(rf"^## {re.escape(title)}[^\n]*\n(.*?)(?=^## |\Z)", README, re.S | re.M)
    assert m, f"README has no '## {title}' section"
    return m.group(1)


def test_first_two_commands_install_and_run_then_install_and_test() -> None:
    blocks = _fenced_blocks(README)
    assert blocks[0] == INSTALL_RUN
    assert blocks[1] == INSTALL_TEST


def test_ci_runs_the_readme_test_command_verbatim() -> None:
    ci_lines = [line.strip() for line in (ROOT / ".ci/run").read_text().splitlines()]
    assert _fenced_blocks(README)[1] in ci_lines


def test_config_reference_is_the_generated_one() -> None:
    assert docs.between(README, docs.CONFIG_MARKERS) == docs.config_reference()


def test_world_reference_is_the_generated_one() -> None:
    assert docs.between(README, docs.WORLD_MARKERS) == docs.world_reference()


def _tables(block: str) -> dict[str, str]:
    """Heading -> table text, for the generated reference blocks."""
    parts = re.split(r"^#{3,4} (.*)$", block, flags=re.M)
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts), 2)}


def _keys_in(table: str) -> set[str]:
    return set(re.findall(r"^\| `([^`]+)` \|", table, re.M))


@pytest.mark.parametrize("root, markers", [(RobotConfig, docs.CONFIG_MARKERS), (WorldSpec, docs.WORLD_MARKERS)],
                         ids=["robot-config", "world-file"])
def test_every_key_is_in_its_own_table(root, markers) -> None:
    """Independent of the renderer: each key path the schema has is a row of the table for its section type."""
    tables = _tables(docs.between(README, markers))
    rows = describe(root)
    assert len(rows) > 20
    missing = []
    for path, *_ in rows:
        heading = docs._heading(docs.table_of(path), "Robot config" if root is RobotConfig else "World file")
        if docs.plain_path(path) not in _keys_in(tables.get(heading, "")):
            missing.append(f"{path} (under {heading})")
    assert not missing, "not in the README's reference: " + ", ".join(missing)


def test_every_section_type_has_a_table() -> None:
    """Each driver/perception/behaviour type a config can select is documented on its own."""
    tables = _tables(docs.between(README, docs.CONFIG_MARKERS))
    from typing import get_args, get_type_hints
    hints = get_type_hints(RobotConfig)
    for section in ("base", "camera", "pantilt", "perception", "behaviour"):
        for member in get_args(hints[section]):
            name = get_args(get_type_hints(member)["type"])[0]
            heading = f"`{section}` with `type: {name}`"
            assert heading in tables, heading
            assert f"`{section}.type`" in tables[heading]


def test_describe_keeps_its_classic_rows_and_adds_union_members_and_list_items() -> None:
    classic = describe(RobotConfig)
    assert all(len(r) == 4 for r in classic)
    paths = [r[0] for r in classic]
    assert "loop.rate" in paths and "camera_mount.height" in paths
    assert "base[type=p2os].port" in paths and "base[type=kobuki].port" in paths
    assert "base[type=mavlink-pwm].ranges[].id" in paths
    assert "perception.distance[type=table].areas" in paths
    detailed = {r.path: r for r in describe(RobotConfig, detail=True)}
    assert detailed["loop.rate"][:4] == next(r for r in classic if r[0] == "loop.rate")
    assert detailed["loop.rate"].unit == "Hz" and detailed["loop.rate"].bounds == "> 0.0, <= 500.0"
    assert detailed["base"].default == {"type": "sim"}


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
    commands = _section("Commands")
    missing = []
    for command, flag in _parser_flags(build_parser(), "robot"):
        if not flag:
            if f"`{command}" not in commands and f"{command} " not in commands:
                missing.append(command)
        elif f"`{flag}" not in commands and f"{flag} " not in commands:
            missing.append(f"{command} {flag}")
    assert not missing, "not in the README's Commands section: " + ", ".join(missing)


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


def test_every_summary_key_a_run_writes_is_documented(tmp_path: Path) -> None:
    out = tmp_path / "summary.json"
    code = main(["run", "--duration", "2", "--no-status", "--summary-json", str(out)])
    assert code == 0
    summary = json.loads(out.read_text())
    documented = set(re.findall(r"^\| `([^`]+)` \|", _section("The run summary"), re.M))
    keys = set(_flatten(summary))
    assert {"time_to_acquire_s", "distance_error_m.p95", "exit_reason", "ticks"} <= keys
    assert not keys - documented, f"summary keys missing from the README: {sorted(keys - documented)}"


def test_summary_exit_reasons_and_exit_codes_are_documented() -> None:
    summary = _section("The run summary")
    for reason in ("duration", "interrupted", "camera-stale", "base-stale", "overrun", "error: "):
        assert f"`{reason}" in summary, reason
    codes = _section("Commands")
    for code in ("0", "2", "3", "130"):
        assert re.search(rf"^\| {code} \|", codes, re.M), code


def test_update_rewrites_only_the_generated_blocks(tmp_path: Path) -> None:
    stale = README.replace(docs.between(README, docs.CONFIG_MARKERS), "| `stale` | row |\n")
    copy = tmp_path / "README.md"
    copy.write_text(stale)
    assert docs.main(["--update", str(copy)]) == 0
    assert copy.read_text() == README
    with pytest.raises(ValueError, match="config-reference"):
        docs.replace_between("no markers here", docs.CONFIG_MARKERS, "x")
