"""Console samples in the README and the docs pages, parsed, run and compared with what the program prints.

The convention (docs/readme/writing-docs.md says it for writers):

- a fenced block whose info string is `console` is a sample that is run;
- each line starting with `$ robot ` is a command (a trailing ` \\` joins
  the next line); the lines after it, up to the next `$ ` line or the end of
  the block, are what it prints, standard output and standard error together;
- a line `...` alone stands for any number of lines (none included); `...`
  inside a line stands for any text within that line;
- a last line `[exit N]` is the exit status; without it the command must
  exit 0;
- trailing spaces do not count.

Commands run in a scratch folder holding `configs/` and `worlds/` of the
checkout (so relative paths in a sample work and the files it writes land
there), one after the other, with `robot` from the test's environment.
Blocks that are not `console` (sh, yaml, text) are not run; `robot ...`
lines in `sh` blocks are only parsed (tests/test_doc_samples.py).
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ELLIPSIS = "..."
EXIT = re.compile(r"^\[exit (\d+)\]$")
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```", re.S | re.M)


@dataclass
class Command:
    argv: list[str]
    expected: list[str] = field(default_factory=list)
    status: int = 0


@dataclass
class Sample:
    path: Path
    line: int
    commands: list[Command]

    @property
    def id(self) -> str:
        return f"{self.path.relative_to(ROOT)}:{self.line}"


def doc_files() -> list[Path]:
    """The README and every page under docs/."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def fenced(text: str) -> list[tuple[str, int, str]]:
    """(info string, line number of the opening fence, body) of each fenced block."""
    return [(m.group(1).strip(), text.count("\n", 0, m.start()) + 1, m.group(2)) for m in FENCE.finditer(text)]


def parse_console(body: str, where: str) -> list[Command]:
    """The commands of one console block; a block that breaks the convention is a ValueError naming the line."""
    lines = body.rstrip("\n").split("\n")
    commands: list[Command] = []
    i = 0
    while i < len(lines):
        line = lines[i].rstrip()
        if line.startswith("$ "):
            text = line[2:]
            while text.endswith("\\") and i + 1 < len(lines):
                i += 1
                text = text[:-1] + " " + lines[i].strip()
            argv = shlex.split(text)
            if not argv or argv[0] != "robot":
                raise ValueError(f"{where}: a console sample runs only `robot` commands, not `{text}`")
            commands.append(Command(argv))
        elif not commands:
            raise ValueError(f"{where}: a console block starts with a `$ robot ...` line, not `{line}`")
        else:
            commands[-1].expected.append(line)
        i += 1
    for c in commands:
        while c.expected and not c.expected[-1]:
            c.expected.pop()
        if c.expected and (m := EXIT.match(c.expected[-1])):
            c.status = int(m.group(1))
            c.expected.pop()
            while c.expected and not c.expected[-1]:
                c.expected.pop()
    if not commands:
        raise ValueError(f"{where}: an empty console block")
    return commands


def samples() -> list[Sample]:
    out = []
    for path in doc_files():
        for info, line, body in fenced(path.read_text()):
            if info == "console":
                out.append(Sample(path, line, parse_console(body, f"{path.relative_to(ROOT)}:{line}")))
    return out


def sh_commands() -> list[tuple[str, list[str]]]:
    """(where, argv) of each `robot ...` line in the sh blocks, comments and the `.venv/bin/` prefix dropped."""
    out = []
    for path in doc_files():
        for info, line, body in fenced(path.read_text()):
            if info != "sh":
                continue
            joined = re.sub(r"\\\n\s*", " ", body)
            for k, text in enumerate(joined.split("\n")):
                text = text.split(" #", 1)[0].strip()
                for part in re.split(r"\s*(?:&&|;)\s*", text):
                    argv = shlex.split(part, comments=True) if part else []
                    if argv and argv[0] in ("robot", ".venv/bin/robot"):
                        out.append((f"{path.relative_to(ROOT)}:{line + 1 + k}", argv[1:]))
    return out


def _pattern(expected: list[str]) -> re.Pattern[str]:
    parts = []
    for line in (e.rstrip() for e in expected):
        if line.strip() == ELLIPSIS:
            parts.append(r"(?:[^\n]*\n)*?")
        else:
            parts.append(".*?".join(re.escape(p) for p in line.split(ELLIPSIS)) + r"\n")
    return re.compile("".join(parts))


def matches(expected: list[str], actual: str) -> bool:
    """Whether the program's output fits the shown one, under the elision convention."""
    text = "".join(line.rstrip() + "\n" for line in actual.rstrip("\n").split("\n")) if actual.strip() else ""
    return _pattern(expected).fullmatch(text) is not None
