"""`robot network CONFIG`: start every camera agent as its own process (and, in simulation, the world), or one.

Each child is `python -m network.process ...`; the launcher only starts
them, waits, and stops them all (SIGTERM, then SIGKILL after a grace) when
the world finishes, one fails, or the user interrupts. It takes no part in
the network: there is no central process among the agents.
"""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

from network.config import load_network_config

log = logging.getLogger("network")


def _cmd(role: str, config: str, extra: list[str], overrides: list[str], log_level: str) -> list[str]:
    cmd = [sys.executable, "-m", "network.process", role, config, "--log-level", log_level]
    for o in overrides:
        cmd += ["--set", o]
    return cmd + extra


def make_site_certs(config: str, overrides: list[str], directory: str, hosts: list[str]) -> int:
    """`robot network CONFIG --make-certs DIR`: a CA and the certificates the shipped ACL names, for this site."""
    from network.certs import DEFAULT_HOSTS, make_certs
    cfg = load_network_config(config, overrides)
    from fakes.building.spec import load_building
    spec = load_building(Path.cwd() / cfg.world)
    cams = [c.name for c in cfg.cameras] if cfg.cameras else [c.name for c in spec.cameras]
    names = [f"camera-{n}" for n in cams] + [f"robot-{r.name}" for r in spec.robots] + ["operator"]
    made = make_certs(directory, names, hosts or DEFAULT_HOSTS)
    for n, (cert, key) in made.items():
        print(f"{n}: {cert} {key}")
    return 0


def launch(config: str, overrides: list[str], camera: str | None = None, duration: float = 60.0,
           requests: list[str] = (), summary: str | None = None, view: str | None = None,
           log_level: str = "WARNING") -> int:
    cfg = load_network_config(config, overrides)
    from fakes.building.spec import load_building
    spec = load_building(Path.cwd() / cfg.world)
    names = [c.name for c in cfg.cameras] if cfg.cameras else [c.name for c in spec.cameras]
    if camera is not None:
        if camera not in names:
            from core.errors import ConfigError
            raise ConfigError(f"--camera: {camera!r} is not one of {names}")
        return subprocess.call(_cmd("agent", config, ["--camera", camera], overrides, log_level))
    children = [subprocess.Popen(_cmd("agent", config, ["--camera", n], overrides, log_level)) for n in names]
    extra = ["--duration", str(duration)]
    for r in requests:
        extra += ["--request", r]
    if summary or view:
        extra += ["--summary-json", summary or str(Path(view).with_suffix(".json"))]
    world = subprocess.Popen(_cmd("world", config, extra, overrides, log_level), stdout=subprocess.DEVNULL)
    try:
        code = world.wait()
        for c in children:
            try:
                c.wait(timeout=15)
            except subprocess.TimeoutExpired:
                c.terminate()
    finally:
        for c in children + [world]:
            if c.poll() is None:
                c.terminate()
                try:
                    c.wait(timeout=5)
                except subprocess.TimeoutExpired:
                    c.kill()
    bad = [n for n, c in zip(names, children) if c.returncode not in (0, None, -15)]
    if bad:
        log.error("agents failed: %s", bad)
    out = Path(summary or Path(view).with_suffix(".json")) if (summary or view) else None
    if out is not None and code == 0 and out.exists():
        import json

        from network.view import draw_view, graph_text
        data = json.loads(out.read_text())
        print(graph_text(data))
        if view:
            draw_view(data, view)
    return code or (1 if bad else 0)
