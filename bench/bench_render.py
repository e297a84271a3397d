"""Render time per frame of the simulated camera, camera moving and still, at three sizes.

Why: rendering is most of a simulated run's time (bench_sim.py splits it by
stage); this isolates the renderer, so a change to it can be judged alone.
The figures depend on the machine and its load: they are printed, never
asserted (the tests check what the renderer draws, not how fast).

    .venv/bin/python bench/bench_render.py            # 10 frames per case
    .venv/bin/python bench/bench_render.py --frames 50
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Sequence

SIZES = ((160, 120), (320, 240), (640, 480))


def measure(frames: int = 10, hfov: float = math.radians(60.0)) -> dict[str, float]:
    """ms per frame for each size, `WxH_moving` (the head turns every frame) and `WxH_still`."""
    from fakes.render import Renderer
    from fakes.world import World
    from fakes.world_file import DEFAULT_WORLD, load_world

    from robot.progress import progress

    world = World(load_world(DEFAULT_WORLD))
    figures: dict[str, float] = {}
    with progress(len(SIZES) * 2 * frames, "bench_render", unit="frame") as bar:
        for width, height in SIZES:
            r = Renderer(world, width, height, hfov)
            r.render(0.0)
            for label, turn in (("moving", 0.01), ("still", 0.0)):
                t0 = time.perf_counter()
                for _ in range(frames):
                    world.head.pan += turn  # a moving camera redraws the whole room every frame
                    r.render(0.0)
                figures[f"{width}x{height}_{label}"] = (time.perf_counter() - t0) / frames * 1e3
                bar.update(frames)  # outside the timed loop
            world.head.pan = 0.0
    return figures


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10, help="frames per case (default 10)")
    args = ap.parse_args(argv)
    if args.frames < 1:
        ap.error("--frames must be at least 1")
    for case, ms in measure(args.frames).items():
        print(f"render {case:>16}: {ms:7.2f} ms/frame")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
