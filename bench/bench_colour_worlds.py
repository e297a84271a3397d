"""How often a config's colour class finds the visible target in worlds drawn as `robot scenarios` draws them.

Why: a colour class learnt in one world (one light level) is what loses the
target in the others, and a closed-loop run is a slow way to see that. Here
each drawn world is stepped to a few times, the camera put 0.9-2.0 m from
the target facing it (+-0.3 rad), one frame rendered and the config's
detector run on it: the share of frames in which a blob overlaps the
target's true box (at least 60 % of it visible, 30 px or more), and the
count of blobs elsewhere (distractors, twins, clutter).

    .venv/bin/python bench/bench_colour_worlds.py configs/sim.yaml
    .venv/bin/python bench/bench_colour_worlds.py configs/sim.yaml --set 'perception.target.colours=[...]'
"""

from __future__ import annotations

import argparse
import math
import random
import sys
from typing import Sequence


def evaluate(config: str, overrides: Sequence[str] = (), worlds: int = 40, seed: int = 1) -> tuple[int, int, int]:
    """(frames with the target found, frames with the target visible, blobs elsewhere)."""
    from core.types import Intrinsics
    from fakes.kinematics import CameraHead
    from fakes.render import Renderer
    from fakes.world import World
    from fakes.world_file import world_from_dict
    from robot.assemble import build_perception
    from robot.config import load_config
    from robot.scenarios import draw_world, platform_draw

    cfg = load_config(config, ["fake=true", *overrides])
    draw = platform_draw(cfg)
    c, m = cfg.camera, cfg.camera_mount
    hfov = math.radians(getattr(c, "hfov_deg", None) or 60.0)
    detector = build_perception(cfg, Intrinsics.from_fov(c.width, c.height, hfov)).detector
    rng = random.Random(0)
    found = seen = others = 0
    for s in range(seed, seed + worlds):
        spec = world_from_dict(draw_world(s, draw, 40.0))
        w = World(spec, seed=s, head=CameraHead(height=m.height, forward=m.forward, tilt=math.radians(m.tilt_deg)))
        r = Renderer(w, c.width, c.height, hfov)
        for at in (3.0, 9.0, 16.0, 24.0):
            while w.time < at:
                w.step(0.05)
            tg, b = w.targets[0], w.body
            a, d = rng.uniform(-math.pi, math.pi), rng.uniform(0.9, 2.0)
            b.x = min(max(tg.x - d * math.cos(a), 0.3), spec.room.width - 0.3)
            b.y = min(max(tg.y - d * math.sin(a), 0.3), spec.room.depth - 0.3)
            b.theta = math.atan2(tg.y - b.y, tg.x - b.x) + rng.uniform(-0.3, 0.3)
            img, _depth, truth = r.render(w.time)
            tp = truth.target(0)
            if tp.box is None or tp.visible_fraction < 0.6 or tp.box[2] * tp.box[3] < 30:
                continue
            x, y, bw, bh = tp.box

            def overlaps(box) -> bool:
                return not (box.x > x + bw or x > box.x + box.w or box.y > y + bh or y > box.y + box.h)

            dets = detector.detect(img, None)
            seen += 1
            found += any(overlaps(det.box) for det in dets)
            others += sum(1 for det in dets if not overlaps(det.box))
    return found, seen, others


def main(argv: Sequence[str] | None = None) -> int:
    from robot.progress import progress

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--worlds", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    print("| config | target found / visible frames | share | blobs elsewhere |")
    print("|---|---|---|---|")
    with progress(len(args.configs), "bench_colour_worlds", unit="config") as bar:
        for cfg in args.configs:
            found, seen, others = evaluate(cfg, args.overrides, args.worlds, args.seed)
            bar.write(f"| {cfg} | {found} / {seen} | {found / seen if seen else 0:.2f} | {others} |", file=sys.stdout)
            bar.update(1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
