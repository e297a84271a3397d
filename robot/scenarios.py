"""`robot scenarios --random N --seed S [CONFIG]`: the follower in N worlds nobody wrote by hand.

Why: every shipped scenario is one hand-written world, and the follower was
tuned in them. Here each world is drawn from stated distributions (docs/readme/
scenarios.md) using only documented world keys, validated like a world file,
and run closed loop exactly as `robot run CONFIG --set fake=true --world FILE`
runs (the real drivers against their byte-level fakes), one process per world
on a pool of `--jobs` processes. What comes out is the distribution of the
run summaries' figures: median, p10, p90 and the worst world with its seed.

World i of `--seed S` is drawn from its own seed S + i, so `--random 1 --seed
S+i` replays that one world, and `--keep-worlds DIR` writes each as a world
file for `robot run`.
"""

from __future__ import annotations

import colorsys
import io
import json
import math
import multiprocessing
import random
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import yaml

from core.errors import ConfigError

# the figures collected from each run summary: (JSON key path, which end is worst)
METRICS: tuple[tuple[str, str], ...] = (
    ("within_tolerance_share", "low"),
    ("longest_loss_s", "high"),
    ("times_lost", "high"),
    ("time_to_acquire_s", "high"),
    ("distance_error_m.median", "high"),
    ("bearing_error_deg.median", "high"),
    ("target_in_view_share", "low"),
    ("reacquire_time_s.worst", "high"),
)
MARGIN = 0.7  # m: waypoints and the robot's start keep this far from the walls


@dataclass(frozen=True)
class Draw:
    """What a drawn world needs from the platform: its target's look and its base's top speed."""

    target: dict[str, Any]  # shape, colour, size, stature of the config's own world's target
    top_speed: float  # m/s


def platform_draw(cfg: Any) -> Draw:
    """The target the config's perception is set up for (from its own sim world) and its base's top speed."""
    from fakes.world_file import load_world

    spec = load_world(cfg.world_path())
    if not spec.targets:
        raise ConfigError(f"sim.world: {cfg.world_path()} has no target, expected one to copy the target's look from")
    t = spec.targets[0]
    target = {"shape": t.shape, "colour": list(t.colour), "size": t.size}
    if t.shape == "person":
        target["stature"] = t.stature
    b = cfg.base
    top = getattr(b, "max_v", None) or getattr(b, "max_speed", None) or 0.5
    return Draw(target, float(top))


def _hue_shift(rgb: Sequence[int], degrees: float) -> list[int]:
    r, g, b = (c / 255.0 for c in rgb)
    h, l, s = colorsys.rgb_to_hls(r, g, b)
    r2, g2, b2 = colorsys.hls_to_rgb((h + degrees / 360.0) % 1.0, l, s)
    return [int(round(255 * c)) for c in (r2, g2, b2)]


def _inside(x: float, y: float, w: float, d: float) -> bool:
    return MARGIN <= x <= w - MARGIN and MARGIN <= y <= d - MARGIN


def _path(rng: random.Random, w: float, d: float) -> list[list[float]]:
    """3-6 waypoints, each leg 1.0-2.5 m long and turning 60-150 deg from the last (sharp turns)."""
    x, y = rng.uniform(MARGIN + 1.0, w - MARGIN - 1.0), rng.uniform(MARGIN + 1.0, d - MARGIN - 1.0)
    pts = [[x, y]]
    heading = rng.uniform(-math.pi, math.pi)
    for _ in range(rng.randint(3, 6) - 1):
        for _try in range(40):
            turn = math.radians(rng.uniform(60.0, 150.0)) * rng.choice((-1.0, 1.0))
            h = heading + turn if len(pts) > 1 else rng.uniform(-math.pi, math.pi)
            leg = rng.uniform(1.0, 2.5)
            nx, ny = x + leg * math.cos(h), y + leg * math.sin(h)
            if _inside(nx, ny, w, d):
                x, y, heading = nx, ny, h
                pts.append([round(x, 3), round(y, 3)])
                break
    pts[0] = [round(pts[0][0], 3), round(pts[0][1], 3)]
    return pts


def draw_world(world_seed: int, draw: Draw, duration: float) -> dict[str, Any]:
    """One world as a world-file mapping, a pure function of its seed and the platform (docs/readme/scenarios.md)."""
    rng = random.Random(world_seed)
    w, d = round(rng.uniform(6.0, 10.0), 2), round(rng.uniform(5.0, 8.0), 2)
    pts = _path(rng, w, d)
    speed = round(rng.uniform(0.1, draw.top_speed), 3)
    start_delay = round(rng.uniform(2.0, 4.0), 2)
    path = {"waypoints": pts, "speed": speed, "loop": True, "start_delay": start_delay,
            "pause": round(rng.choice((0.0, rng.uniform(0.0, 1.0))), 2)}
    target = dict(draw.target, name="target", path=path)
    # the robot: 1.2-2.0 m from the target's start, facing it within +/- 60 deg
    x0, y0 = pts[0]
    for _try in range(100):
        a = rng.uniform(-math.pi, math.pi)
        r = rng.uniform(1.2, 2.0)
        rx, ry = x0 + r * math.cos(a), y0 + r * math.sin(a)
        if _inside(rx, ry, w, d):
            break
    else:
        rx, ry, a = min(max(x0 - 1.2, MARGIN), w - MARGIN), y0, 0.0
    facing = math.atan2(y0 - ry, x0 - rx) + math.radians(rng.uniform(-60.0, 60.0))
    world: dict[str, Any] = {
        "duration": duration,
        "seed": world_seed,
        "robot": {"x": round(rx, 3), "y": round(ry, 3), "theta": round(math.remainder(facing, 2 * math.pi), 4)},
        "room": _room(rng, w, d),
        "targets": [target],
        "occluders": _occlusions(rng, path, duration, draw),
        "distractors": _distractors(rng, w, d, draw),
        "lighting": {"brightness": round(rng.uniform(0.4, 1.5), 3), "ambient": round(rng.uniform(0.25, 0.6), 3),
                     "drift": {"amplitude": round(rng.uniform(0.0, 0.25), 3),
                               "period": round(rng.uniform(10.0, 60.0), 1)}},
        "camera_noise": {"sigma": round(rng.uniform(1.0, 8.0), 2)},
    }
    return world


def _room(rng: random.Random, w: float, d: float) -> dict[str, Any]:
    """Clutter the world supports: floor tiles of random (often warm) colours and size, wall paint and panels."""
    def grey_warm() -> list[int]:
        base = rng.uniform(70, 200)
        warm = rng.uniform(0.0, 35.0)
        return [int(min(255, base + warm)), int(base + warm / 3), int(max(0, base - warm))]

    return {"width": w, "depth": d, "wall_height": 2.5,
            "floor": {"texture": rng.choice(("checker", "checker", "plain")), "colour_a": grey_warm(),
                      "colour_b": grey_warm(), "tile": round(rng.uniform(0.2, 0.8), 2)},
            "wall_colour": grey_warm(), "wall_texture": rng.random() < 0.7}


def _occlusions(rng: random.Random, path: dict[str, Any], duration: float, draw: Draw) -> list[dict[str, Any]]:
    """0-3 panels, each appearing for 0.5-3 s while the target moves, across its track 0.5 m behind it."""
    from fakes.paths import ScriptedPath
    from fakes.world_file import PathSpec

    sp = ScriptedPath(PathSpec(waypoints=[tuple(p) for p in path["waypoints"]], speed=path["speed"], loop=True,
                               start_delay=path["start_delay"], pause=path["pause"]))
    out: list[dict[str, Any]] = []
    t = path["start_delay"] + 3.0
    high = 2.0 if draw.target["shape"] == "person" else 1.2
    for _ in range(rng.randint(0, 3)):
        t += rng.uniform(2.0, 8.0)
        length = rng.uniform(0.5, 3.0)
        if t + length > duration - 2.0:
            break
        x, y, heading = sp.at(t)
        out.append({"x": round(x - 0.5 * math.cos(heading), 3), "y": round(y - 0.5 * math.sin(heading), 3),
                    "width": 2.0, "height": high, "angle": round(heading + math.pi / 2, 4),
                    "colour": [int(rng.uniform(40, 200)) for _ in range(3)],
                    "appear_at": round(t, 3), "disappear_at": round(t + length, 3)})
        t += length
    return out


def _distractors(rng: random.Random, w: float, d: float, draw: Draw) -> list[dict[str, Any]]:
    """0-6: some near the target's hue (12-30 deg away), a same-coloured twin in a third of the worlds, others any hue."""
    out: list[dict[str, Any]] = []
    colour = draw.target["colour"]
    n = rng.randint(0, 6)
    twin = n > 0 and rng.random() < 1 / 3
    for i in range(n):
        kind = rng.choice(("patch", "ball", "box"))
        if i == 0 and twin:
            c = list(colour)
            kind = "ball" if draw.target["shape"] != "person" else "patch"
        elif rng.random() < 0.5:
            c = _hue_shift(colour, rng.choice((-1, 1)) * rng.uniform(12.0, 30.0))
        else:
            c = [int(rng.uniform(0, 255)) for _ in range(3)]
        if kind == "patch":  # on a wall
            side = rng.randrange(4)
            x = (rng.uniform(0.3, w - 0.3), w, rng.uniform(0.3, w - 0.3), 0.0)[side]
            y = (d, rng.uniform(0.3, d - 0.3), 0.0, rng.uniform(0.3, d - 0.3))[side]
            out.append({"shape": "patch", "colour": c, "x": round(x, 3), "y": round(y, 3),
                        "z": round(rng.uniform(0.4, 1.5), 2), "size": round(rng.uniform(0.2, 0.6), 2)})
        else:
            size = draw.target["size"] if (i == 0 and twin) else round(rng.uniform(0.15, 0.4), 2)
            out.append({"shape": kind, "colour": c, "x": round(rng.uniform(0.4, w - 0.4), 3),
                        "y": round(rng.uniform(0.4, d - 0.4), 3), "size": size})
    return out


def _get(summary: dict[str, Any], key: str) -> Any:
    v: Any = summary
    for part in key.split("."):
        v = v.get(part) if isinstance(v, dict) else None
    return v


def _run_one(job: tuple[str, list[str], int, float, str | None]) -> dict[str, Any]:
    """One world in its own process: draw, write, run closed loop, keep the summary's figures."""
    import logging

    from fakes.world_file import world_from_dict
    from robot.config import load_config
    from robot.run import run

    logging.getLogger().setLevel(logging.ERROR)
    config, overrides, world_seed, duration, keep = job
    cfg = load_config(config, ["fake=true", *overrides])
    world = draw_world(world_seed, platform_draw(cfg), duration)
    world_from_dict(world, source=f"random world {world_seed}")  # every key documented and in range
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(keep) / f"world-{world_seed}.yaml" if keep else Path(tmp) / f"world-{world_seed}.yaml"
        path.write_text(f"# robot scenarios: random world, seed {world_seed}\n" + yaml.safe_dump(world, sort_keys=False, default_flow_style=None))
        try:
            code, summary = run(cfg, str(path), world_seed, duration, out=io.StringIO(), status=False)
        except Exception as exc:  # one world that cannot even be assembled must not lose the others' figures
            code, summary = 2, {"exit_reason": f"error: {type(exc).__name__}: {exc}"}
    row: dict[str, Any] = {"seed": world_seed, "exit_code": code, "exit_reason": summary.get("exit_reason"),
                           "target_speed_m_s": world["targets"][0]["path"]["speed"],
                           "occlusions": len(world["occluders"]), "distractors": len(world["distractors"]),
                           "brightness": world["lighting"]["brightness"]}
    for key, _ in METRICS:
        row[key] = _get(summary, key)
    row["time_factor"] = summary.get("time_factor")
    return row


def _pct(values: list[float], q: float) -> float | None:
    import numpy as np

    return round(float(np.percentile(values, q)), 4) if values else None


def distribution(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Median, p10, p90 and the worst world (value and seed) of each figure; a missing value (never
    acquired) counts as the worst for time_to_acquire_s and is listed apart."""
    out: dict[str, Any] = {}
    for key, worst_end in METRICS:
        vals = [(r[key], r["seed"]) for r in rows if r.get(key) is not None]
        nums = [v for v, _ in vals]
        if not vals:
            out[key] = {"median": None, "p10": None, "p90": None, "worst": None, "worst_seed": None}
            continue
        worst = min(vals) if worst_end == "low" else max(vals)
        out[key] = {"median": _pct(nums, 50), "p10": _pct(nums, 10), "p90": _pct(nums, 90),
                    "worst": worst[0], "worst_seed": worst[1]}
    return out


def format_table(report: dict[str, Any]) -> str:
    lines = [f"{report['worlds']} random worlds, seed {report['seed']}, {report['duration_s']:.0f} s each, "
             f"config {report['config']}",
             f"{'figure':28s} {'median':>9s} {'p10':>9s} {'p90':>9s} {'worst':>9s}  worst world"]

    def f(v: Any) -> str:
        return "n/a" if v is None else f"{v:.3f}"

    for key, d in report["metrics"].items():
        seed = d["worst_seed"]
        lines.append(f"{key:28s} {f(d['median']):>9s} {f(d['p10']):>9s} {f(d['p90']):>9s} {f(d['worst']):>9s}  "
                     + ("" if seed is None else f"--random 1 --seed {seed}"))
    lines.append(f"never acquired: {len(report['never_acquired'])} world(s) {report['never_acquired'] or ''}".rstrip())
    lines.append(f"lost for more than 3 s: {len(report['lost_over_3s'])} world(s) {report['lost_over_3s'] or ''}".rstrip())
    if report["failed"]:
        lines.append(f"runs that ended in an error: {report['failed']}")
    return "\n".join(lines)


def scenarios(config: str | None, overrides: list[str], n: int, seed: int, duration: float, jobs: int,
              json_file: str | None = None, keep_worlds: str | None = None, out: Any = None) -> int:
    """Run N drawn worlds; print the table (and write the JSON). Exit 0, or 1 when a run ended in an error."""
    from robot.config import load_config, resolve_config_path
    from robot.progress import progress

    out = out or sys.stdout
    if n < 1:
        raise ConfigError(f"--random: {n}, expected at least 1 world")
    if jobs < 1:
        raise ConfigError(f"--jobs: {jobs}, expected at least 1 process")
    path = str(resolve_config_path(config))
    cfg = load_config(path, ["fake=true", *overrides])  # a bad config fails here, once, not in every worker
    platform_draw(cfg)
    if keep_worlds:
        Path(keep_worlds).mkdir(parents=True, exist_ok=True)
    work = [(path, list(overrides), seed + i, duration, keep_worlds) for i in range(n)]
    rows: list[dict[str, Any]] = []
    with progress(n, "robot scenarios", unit="world") as bar:
        if jobs == 1 or n == 1:
            for j in work:
                rows.append(_run_one(j))
                bar.update(1)
        else:
            with multiprocessing.get_context("spawn").Pool(min(jobs, n)) as pool:
                for row in pool.imap_unordered(_run_one, work, chunksize=1):  # the bar moves as each world ends
                    rows.append(row)
                    bar.update(1)
    rows.sort(key=lambda r: r["seed"])
    report: dict[str, Any] = {
        "config": path, "platform": cfg.name, "seed": seed, "worlds": n, "duration_s": duration,
        "metrics": distribution(rows),
        "never_acquired": [r["seed"] for r in rows if r.get("time_to_acquire_s") is None and r["exit_code"] in (0, 130)],
        "lost_over_3s": [r["seed"] for r in rows if (r.get("longest_loss_s") or 0.0) > 3.0],
        "failed": [r["seed"] for r in rows if r["exit_code"] not in (0, 130)],
        "runs": rows,
    }
    print(format_table(report), file=out)
    if json_file:
        Path(json_file).write_text(json.dumps(report, indent=2) + "\n")
    return 1 if report["failed"] else 0
