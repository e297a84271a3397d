"""`robot plot run.mcap --out run.png`: distance, bearing, speed and state over time, and the run's summary.

Why after the fact: the operator page shows the last minute while the robot
runs; a recording holds the whole run, and this is its one-look picture
(the simulated ground truth drawn beside what the robot believed).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from core.errors import ConfigError, RobotError
from robot.mcap_read import read_recording
from robot.tickdata import followed

TOPICS = {"/state", "/percept", "/command", "/base/state", "/truth", "/state/change"}


def series(path: str) -> dict[str, Any]:
    """The plotted columns, by tick time (s): what `plot` draws and what its summary counts."""
    rec = read_recording(path, TOPICS)
    states = rec.by_tick("/state")
    if not states:
        raise RobotError(f"{path}: no ticks recorded (is it a `robot run --record` file?)")
    percepts, commands, bases, truths = (rec.by_tick(t) for t in ("/percept", "/command", "/base/state", "/truth"))
    ticks = sorted(states)
    out: dict[str, Any] = {"t": [], "distance": [], "bearing": [], "v_cmd": [], "v": [], "state": [],
                           "truth_distance": [], "truth_bearing": []}
    for k in ticks:
        out["t"].append(states[k]["now"])
        tg = followed((percepts.get(k) or {}).get("percept"))
        out["distance"].append(tg["distance"] if tg and tg["distance"] is not None else math.nan)
        out["bearing"].append(math.degrees(tg["bearing"]) if tg else math.nan)
        out["v_cmd"].append(commands.get(k, {}).get("v", math.nan))
        out["v"].append(bases.get(k, {}).get("v", math.nan))
        out["state"].append(states[k]["state"])
        tt = (truths.get(k) or {}).get("targets") or []
        out["truth_distance"].append(tt[0]["distance"] if tt else math.nan)
        out["truth_bearing"].append(math.degrees(tt[0]["bearing"]) if tt else math.nan)
    out["changes"] = [m.data for m in rec.topic("/state/change")]
    out["truncated"] = rec.truncated
    return out


def summary_text(s: dict[str, Any]) -> str:
    t = s["t"]
    span = t[-1] - t[0] if len(t) > 1 else 0.0
    n = len(t)
    share = {}
    for name in s["state"]:
        share[name] = share.get(name, 0) + 1
    parts = ", ".join(f"{k} {100 * v / n:.0f} %" for k, v in sorted(share.items(), key=lambda kv: -kv[1]))
    seen = sum(1 for d in s["bearing"] if not math.isnan(d))
    return (f"{span:.1f} s, {n} ticks, target seen on {100 * seen / n:.0f} % of ticks, "
            f"{len(s['changes'])} state changes; {parts}" + ("; (cut short)" if s["truncated"] else ""))


def plot(path: str, out: str) -> int:
    from robot.operator import _need

    _need("matplotlib", "robot plot", "plot")
    _need("mcap", "robot plot", "record")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    target = Path(out)
    if target.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ConfigError(f"--out {out}: expected a .png, .svg or .pdf file")
    s = series(path)
    t = s["t"]
    names = list(dict.fromkeys(s["state"]))
    fig, ax = plt.subplots(4, 1, sharex=True, figsize=(10, 8), height_ratios=[3, 3, 3, 2])
    ax[0].plot(t, s["distance"], label="seen")
    if any(not math.isnan(x) for x in s["truth_distance"]):
        ax[0].plot(t, s["truth_distance"], "--", color="grey", label="ground truth")
    ax[0].set_ylabel("distance (m)")
    ax[1].plot(t, s["bearing"], label="seen")
    if any(not math.isnan(x) for x in s["truth_bearing"]):
        ax[1].plot(t, s["truth_bearing"], "--", color="grey", label="ground truth")
    ax[1].set_ylabel("bearing (deg)")
    ax[2].plot(t, s["v_cmd"], label="command")
    ax[2].plot(t, s["v"], label="measured")
    ax[2].set_ylabel("speed (m/s)")
    ax[3].step(t, [names.index(x) for x in s["state"]], where="post")
    ax[3].set_yticks(range(len(names)), names)
    ax[3].set_xlabel("time (s)")
    for a in ax[:3]:
        a.legend(loc="upper right", fontsize=8)
        a.grid(alpha=0.3)
    fig.suptitle(f"{Path(path).name}: {summary_text(s)}", fontsize=9)
    fig.tight_layout()
    target.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(target, dpi=90)
    plt.close(fig)
    print(f"{target}: {summary_text(s)}")
    return 0


__all__ = ["plot", "series", "summary_text"]
