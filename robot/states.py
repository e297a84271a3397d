"""`robot states CONFIG`: print the behaviour's state machine, as text or (where Graphviz is installed) PNG/SVG."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from typing import TextIO

from core.errors import RobotError
from robot.config import load_config


def _machine(cfg) -> tuple[list[str], list[dict], str]:
    from behaviours.follow import STATES, TRANSITIONS
    return STATES, TRANSITIONS, "search"


def as_text(states: list[str], transitions: list[dict], initial: str) -> str:
    lines = [f"states: {', '.join(states)} (initial: {initial})", "transitions:"]
    for t in transitions:
        sources = t["source"] if isinstance(t["source"], list) else [t["source"]]
        guard = f" [if {t['conditions']}]" if t.get("conditions") else ""
        for s in sources:
            lines.append(f"  {s} --{t['trigger']}{guard}--> {t['dest']}")
    return "\n".join(lines)


def as_dot(states: list[str], transitions: list[dict], initial: str) -> str:
    out = ["digraph follow {", "  rankdir=LR;", '  node [shape=box, style=rounded, fontname="Helvetica"];',
           f'  start [shape=point]; start -> "{initial}";']
    out += [f'  "{s}";' for s in states]
    for t in transitions:
        sources = t["source"] if isinstance(t["source"], list) else [t["source"]]
        label = t["trigger"] + (f"\\n[{t['conditions']}]" if t.get("conditions") else "")
        out += [f'  "{s}" -> "{t["dest"]}" [label="{label}", fontsize=10];' for s in sources]
    out.append("}")
    return "\n".join(out) + "\n"


def states(path: str | None, overrides: list[str], fmt: str = "text", out_file: str | None = None,
           out: TextIO | None = None) -> int:
    out = out or sys.stdout
    cfg = load_config(path, overrides)
    st, tr, initial = _machine(cfg)
    if fmt == "text" and out_file:  # --out states.svg says the format by its suffix
        fmt = {".dot": "dot", ".gv": "dot", ".png": "png", ".svg": "svg"}.get(Path(out_file).suffix.lower(), "text")
    if fmt == "text" and out_file:
        Path(out_file).write_text(as_text(st, tr, initial) + "\n")
        return 0
    if fmt == "text":
        print(as_text(st, tr, initial), file=out)
        return 0
    dot = as_dot(st, tr, initial)
    if fmt == "dot":
        if out_file:
            Path(out_file).write_text(dot)
        else:
            out.write(dot)
        return 0
    exe = shutil.which("dot")
    if exe is None:
        raise RobotError(f"--format {fmt}: Graphviz's `dot` is not installed (apt-get install graphviz); "
                         "use --format dot or text")
    target = out_file or f"states.{fmt}"
    subprocess.run([exe, f"-T{fmt}", "-o", target], input=dot.encode(), check=True, timeout=30)
    print(f"wrote {target}", file=out)
    return 0
