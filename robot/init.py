"""`robot init NAME --platform P`: a new config from a platform's shipped one, ready to run where it is written.

The README used to say "copy the closest platform file"; the copy then kept
`sim.world: ../worlds/default.yaml`, which means nothing outside the
checkout. Here the shipped file (package data, so this works from an
installed copy) is written with its world named as a shipped world
(`default.yaml`, found by core/paths.py's rule) and its `name:` set to the
new file's, and it is loaded back before the command says it is done. An
existing file is never overwritten.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import TextIO

from core.errors import ConfigError

# --platform -> what the shipped config (configs/<name>.yaml) describes
PLATFORMS = {
    "pioneer": "Pioneer 2/3 on P2OS with a Sony VISCA PTZ camera",
    "kobuki": "Kobuki with an RGB-D camera",
    "pwm": "MAVLink PWM motor board with a webcam and ultrasonic rangers",
    "sim": "the simulated robot",
}

_WORLD_LINE = re.compile(r"^(?P<indent>[ \t]+)world:[ \t]*(?:\S*/)?worlds/(?P<file>[^\s/#]+)[ \t]*(?:#.*)?$", re.M)
_NAME_LINE = re.compile(r"^name:[ \t]*\S.*$", re.M)


def target_path(name: str) -> Path:
    """NAME.yaml, or NAME itself when it already ends in .yaml/.yml."""
    p = Path(name).expanduser()
    return p if p.suffix.lower() in (".yaml", ".yml") else p.with_name(p.name + ".yaml")


def config_text(platform: str, name: str) -> str:
    """The shipped config of `platform`, re-pointed to a shipped world and renamed `name`, with a header."""
    from core.paths import shipped

    if platform not in PLATFORMS:
        raise ConfigError(f"--platform: {platform!r}, expected one of {', '.join(PLATFORMS)}")
    text = (shipped("configs") / f"{platform}.yaml").read_text(encoding="utf-8")
    text = _WORLD_LINE.sub(lambda m: f"{m['indent']}world: {m['file']}   # a shipped world (how world paths are "
                                     "found: docs/readme/cli.md)", text, count=1)
    text = _NAME_LINE.sub(f"name: {_yaml_scalar(name)}", text, count=1)
    header = (f"# Written by `robot init {name} --platform {platform}` from the shipped {platform}.yaml\n"
              f"# ({PLATFORMS[platform]}); the comments below are the shipped file's.\n")
    return header + text


def init(name: str, platform: str, out: TextIO | None = None) -> int:
    """Write the new config, refusing to overwrite; then load it back so it is known to work. Exit status 0."""
    from robot.cli_args import check_writable
    from robot.config import load_config

    out = out or sys.stdout
    path = target_path(name)
    if path.exists():
        raise ConfigError(f"robot init: {path} already exists; choose another name or remove it first")
    check_writable("robot init", str(path))
    text = config_text(platform, path.stem)
    with path.open("x", encoding="utf-8") as f:
        f.write(text)
    try:
        load_config(path)
        load_config(path, ["fake=true"]).world_path()  # the simulation finds its world from here
    except ConfigError:
        path.unlink()  # a file that does not load is not left behind as if it were good
        raise
    print(f"wrote {path} (from the shipped {platform} config: {PLATFORMS[platform]})", file=out)
    print(f"in simulation:  robot run {path} --set fake=true --duration 5", file=out)
    if platform != "sim":
        print(f"on the robot:   robot check {path}   (set the ports first)", file=out)
    return 0


def _yaml_scalar(text: str) -> str:
    """A name as a plain YAML scalar when it reads back as that string, else double-quoted (JSON is YAML 1.2)."""
    import json

    if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.-]*", text) and text.lower() not in ("true", "false", "null"):
        return text
    return json.dumps(text)
