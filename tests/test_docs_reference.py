"""The generated references in docs/reference/ are what the schemas say now, key for key.

After changing a config or world class: `.venv/bin/python -m robot.docs --write`.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import get_args, get_type_hints

import pytest

from core.schema import describe
from fakes.world_file import WorldSpec
from robot import docs
from robot.config import RobotConfig

ROOT = Path(__file__).resolve().parent.parent


def _page(rel: str) -> str:
    return (ROOT / rel).read_text()


def test_the_committed_reference_pages_are_the_generated_ones() -> None:
    assert docs.stale_pages() == [], "run .venv/bin/python -m robot.docs --write"


def _tables(page: str) -> dict[str, str]:
    """Heading -> table text."""
    parts = re.split(r"^#{2,4} (.*)$", page, flags=re.M)
    return {parts[i].strip(): parts[i + 1] for i in range(1, len(parts), 2)}


def _keys_in(table: str) -> set[str]:
    return set(re.findall(r"^\| `([^`]+)` \|", table, re.M))


@pytest.mark.parametrize("root, rel, title", [(RobotConfig, "docs/reference/config.md", "Robot config"),
                                              (WorldSpec, "docs/reference/world.md", "World file")],
                         ids=["robot-config", "world-file"])
def test_every_key_is_in_its_own_table(root, rel: str, title: str) -> None:
    """Independent of the renderer: each key path the schema has is a row of the table for its section type."""
    tables = _tables(_page(rel))
    rows = describe(root)
    assert len(rows) > 20
    missing = []
    for path, *_ in rows:
        heading = docs._heading(docs.table_of(path), title)
        if docs.plain_path(path) not in _keys_in(tables.get(heading, "")):
            missing.append(f"{path} (under {heading})")
    assert not missing, f"not in {rel}: " + ", ".join(missing)


def test_every_section_type_has_a_table() -> None:
    """Each driver/perception/behaviour type a config can select is documented on its own."""
    tables = _tables(_page("docs/reference/config.md"))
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


def test_write_rewrites_a_stale_page_and_check_names_it(tmp_path: Path, capsys) -> None:
    for rel in docs.PAGES:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(_page(rel))
    stale = tmp_path / "docs/reference/config.md"
    stale.write_text(_page("docs/reference/config.md").replace("| `loop.rate` |", "| `loop.stale` |"))
    assert docs.main(["--check", "--root", str(tmp_path)]) == 1
    assert "docs/reference/config.md: out of date" in capsys.readouterr().err
    assert docs.main(["--write", "--root", str(tmp_path)]) == 0
    assert stale.read_text() == _page("docs/reference/config.md")
    assert docs.main(["--check", "--root", str(tmp_path)]) == 0
