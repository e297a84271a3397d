"""The README stays a short front door: its first two commands, CI's command, its length, its links, its command list.

Everything else is in the docs site (docs/, mkdocs.yml), checked by
tests/test_docs.py, tests/test_docs_reference.py and tests/test_doc_samples.py.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from robot.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()

INSTALL_RUN = "python3 -m venv .venv && .venv/bin/pip install -e . && .venv/bin/robot run"
INSTALL_TEST = ("python3 -m venv .venv && .venv/bin/pip install -q -e '.[test]' && "
                ".venv/bin/python -m pytest")
MAX_LINES = 300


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


def test_the_readme_is_short() -> None:
    assert README.count("\n") < MAX_LINES


def test_every_relative_link_in_the_readme_names_a_file_that_exists() -> None:
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README)
    local = [link for link in links if "://" not in link]
    assert len(local) > 10
    missing = [link for link in local if not (ROOT / link).exists()]
    assert not missing, f"README links to files that are not there: {missing}"


def _subcommands(parser: argparse.ArgumentParser) -> list[str]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return list(action.choices)
    return []


def test_every_command_has_its_line_in_the_readme() -> None:
    commands = _section("Commands")
    names = _subcommands(build_parser())
    assert len(names) >= 10
    missing = [n for n in names if not re.search(rf"^- `robot {re.escape(n)}\b", commands, re.M)]
    assert not missing, f"not listed in the README's Commands section: {missing}"
