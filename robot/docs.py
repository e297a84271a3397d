"""`python -m robot.docs`: the README's configuration and world-file references, generated from the schemas.

The tables are printed from `core.schema.describe`, so the README cannot
disagree with the loader about a key, its type, default, unit or bounds:
tests/test_readme.py regenerates them and compares them with the text
between the README's markers. After changing a config class, refresh the
README with `python -m robot.docs --update README.md`.

One table per section; a section whose driver is chosen by `type` (base,
camera, pantilt, perception, behaviour, and the distance model inside
perception) gets one table per type. Keys are shown as full dotted paths
(`base.port`), list items as `ranges[].x`.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path
from typing import Any, Sequence

from core.schema import FieldDoc, describe

CONFIG_MARKERS = ("<!-- config-reference:start -->", "<!-- config-reference:end -->")
WORLD_MARKERS = ("<!-- world-reference:start -->", "<!-- world-reference:end -->")

_SELECTOR = re.compile(r"\[type=([^\]]+)\]")


def plain_path(path: str) -> str:
    """A describe() path as a user writes it in YAML: `base[type=p2os].port` -> `base.port`."""
    return _SELECTOR.sub("", path)


def table_of(path: str) -> str:
    """Which table a row goes in: the innermost `[type=X]` section, else the top-level section."""
    matches = list(_SELECTOR.finditer(path))
    if matches:
        return path[: matches[-1].end()]
    head, _, rest = path.partition(".")
    return head if rest else ""


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _default(v: Any) -> str:
    if v == "(see below)":
        return "see below"
    if v == "(required)":
        return "required"
    if v is None:
        return "`null`"
    if isinstance(v, bool):
        return f"`{str(v).lower()}`"
    if isinstance(v, str):
        return f"`{v}`" if v else '`""`'
    if isinstance(v, dict) and set(v) == {"type"}:
        return f"`type: {v['type']}`"
    if isinstance(v, (list, dict)):
        return f"`{json.dumps(v)}`"
    return f"`{v!r}`"


def _heading(table: str, root: str) -> str:
    if not table:
        return f"{root} (top level)"
    matches = list(_SELECTOR.finditer(table))
    if not matches:
        return f"`{table}`"
    inner = matches[-1]
    section = plain_path(table[: inner.start()])
    text = f"`{section}` with `type: {inner.group(1)}`"
    if len(matches) > 1:
        outer = matches[-2]
        text += f" (inside `{plain_path(table[: outer.start()])}` with `type: {outer.group(1)}`)"
    return text


def render(rows: Sequence[FieldDoc], root: str = "keys", level: str = "####") -> str:
    """Markdown tables, one per section and section type, in the schema's order."""
    tables: dict[str, list[FieldDoc]] = {}
    for r in rows:
        tables.setdefault(table_of(r.path), []).append(r)
    out: list[str] = []
    for table, items in tables.items():
        out.append(f"{level} {_heading(table, root)}")
        out.append("")
        out.append("| key | type | default | unit | range | meaning |")
        out.append("| --- | --- | --- | --- | --- | --- |")
        for r in items:
            out.append(f"| `{plain_path(r.path)}` | {_cell(r.type)} | {_cell(_default(r.default))} | "
                       f"{_cell(r.unit)} | {_cell(r.bounds)} | {_cell(r.doc)} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def config_rows() -> list[FieldDoc]:
    from robot.config import RobotConfig
    return describe(RobotConfig, detail=True)


def world_rows() -> list[FieldDoc]:
    from fakes.world_file import WorldSpec
    return describe(WorldSpec, detail=True)


def config_reference() -> str:
    """Every key of a robot config file (configs/*.yaml)."""
    return render(config_rows(), "Robot config", "###")


def world_reference() -> str:
    """Every key of a world file (worlds/*.yaml)."""
    return render(world_rows(), "World file")


def between(text: str, markers: tuple[str, str]) -> str:
    """The text between a pair of markers (stripped), or raise ValueError naming the missing marker."""
    start, end = markers
    if start not in text or end not in text:
        raise ValueError(f"README has no {start} ... {end} block")
    return text.split(start, 1)[1].split(end, 1)[0].strip("\n") + "\n"


def replace_between(text: str, markers: tuple[str, str], body: str) -> str:
    between(text, markers)  # raises when a marker is missing
    start, end = markers
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    return f"{head}{start}\n{body.rstrip()}\n{end}{tail}"


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m robot.docs", description=__doc__.splitlines()[0])
    ap.add_argument("which", nargs="?", default="config", choices=["config", "world"],
                    help="which reference to print (default config)")
    ap.add_argument("--update", metavar="README", default=None,
                    help="rewrite both references in place between their markers instead of printing")
    args = ap.parse_args(argv)
    if args.update:
        p = Path(args.update)
        text = p.read_text()
        text = replace_between(text, CONFIG_MARKERS, config_reference())
        text = replace_between(text, WORLD_MARKERS, world_reference())
        p.write_text(text)
        return 0
    sys.stdout.write(config_reference() if args.which == "config" else world_reference())
    return 0


if __name__ == "__main__":
    sys.exit(main())
