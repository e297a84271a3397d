"""Where files named in a config or on the command line are found: the shipped configs and worlds, and a world path.

A config copied out of the checkout (`cp configs/pioneer.yaml ~/myrobot.yaml`)
still says `sim.world: ../worlds/default.yaml`, and `--world` used to be
relative to the current directory while `--set sim.world=` was relative to
the config. One rule now serves both keys (docs/readme/cli.md):

1. an absolute path is used as it is;
2. a relative path is looked for next to the config file,
3. then in the current directory,
4. then, when it is a bare file name or a path inside a `worlds` folder
   (`default.yaml`, `worlds/occlusion.yaml`, `../worlds/default.yaml`,
   `worlds/network/building.yaml`), in the package's own worlds/ (package
   data, so an installed copy has them).

Other files a config names (the camera network's Zenoh config and key file)
follow rules 1-3 (`resolve_beside`).

A world found nowhere is a ConfigError naming the key (`sim.world` or
`--world`) and every path tried.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from core.errors import ConfigError


def shipped(package: str) -> Path:
    """The folder of a data package shipped with the program: "worlds" or "configs"."""
    return Path(str(resources.files(package)))


def world_candidates(value: str | Path, config_source: str | Path | None = None) -> list[Path]:
    """Every place the rule above looks for the world `value`, in order, without repeats."""
    p = Path(value).expanduser()
    if p.is_absolute():
        return [p]
    tried: list[Path] = []
    if config_source:
        tried.append(Path(config_source).parent / p)
    tried.append(Path.cwd() / p)
    if p.parent == Path("."):
        tried.append(shipped("worlds") / p.name)
    elif "worlds" in p.parts:
        inside = p.parts[len(p.parts) - 1 - p.parts[::-1].index("worlds") + 1:]
        tried.append(shipped("worlds").joinpath(*inside))
    out: list[Path] = []
    for t in tried:
        if not any(_same(t, o) for o in out):
            out.append(t)
    return out


def resolve_world(value: str | Path, key: str, config_source: str | Path | None = None) -> Path:
    """The first existing file among `world_candidates`; else a ConfigError naming `key` and the paths tried."""
    tried = world_candidates(value, config_source)
    for t in tried:
        if t.is_file():
            tidy = Path(os.path.normpath(t))  # configs/../worlds/x.yaml -> worlds/x.yaml, if that is the same file
            return tidy if tidy.is_file() and tidy.samefile(t) else t
    where = "; ".join(str(t) for t in tried)
    raise ConfigError(f"{key}: world file {str(value)!r} not found (tried {where}); expected an existing world "
                      "file: absolute, next to the config, in the current directory, or a shipped world's name "
                      "(default.yaml)", str(config_source) if config_source else None)


def resolve_beside(value: str | Path, key: str, config_source: str | Path | None = None) -> Path:
    """A file a config names: absolute as given, else next to the config, else in the current directory.

    Why: a config copied elsewhere keeps working with the files copied beside
    it, and one in the checkout keeps working from the checkout's root.
    """
    p = Path(value).expanduser()
    tried = [p] if p.is_absolute() else ([Path(config_source).parent / p] if config_source else []) + [Path.cwd() / p]
    for t in tried:
        if t.is_file():
            return t
    where = "; ".join(str(t) for t in tried)
    raise ConfigError(f"{key}: file {str(value)!r} not found (tried {where}); expected an existing file, absolute, "
                      "next to the config or in the current directory", str(config_source) if config_source else None)


def _same(a: Path, b: Path) -> bool:
    return a.resolve() == b.resolve()
