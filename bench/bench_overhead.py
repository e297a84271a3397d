"""Seed 003's requirements R1-R10 on the simulated testbed, printed as its Table 6.1 (issue 15).

    .venv/bin/python bench/bench_overhead.py            # ~3 min on a quiet core
    .venv/bin/python bench/bench_overhead.py --quick    # shorter runs, same table
    .venv/bin/python bench/bench_overhead.py --world worlds/overhead/fleet7.yaml --json out.json

Experiments (the seed's own in brackets):
- main: worlds/overhead/fleet7.yaml, seven identical cars (one black, one
  white) touching and brushing past each other, a hand over cars, room
  light 0.8-1.25, a projected scene that changes every 4 s. R2, R3, R4, R5
  (by heading bin), R6 (by light level), R8 (by scene epoch), R9 (black and
  white cars, identity swaps) [Tables 5.2, 5.3];
- speed: the first k = 1..7 cars of the main world, 300 pre-rendered
  frames at 640x480; only the tracker's `step` is timed, as CPU time of this
  process (`time.process_time`) and wall time, pinned to one core
  (os.sched_setaffinity) with one OpenCV thread. The machine's load average
  is printed with it, since other jobs share the core's caches [Table 5.1];
- velocity: one car round a loop at 25/50/75/100 % of 0.3 m/s on a plain
  white projection, 500 frames each; a loss is a frame where the car is not
  seen or off by a car length or more [Table 5.4];
- orientation: one still car of each of the seed's eight colours at 72
  headings 5 degrees apart, each on a different projected scene; the
  static orientation of one frame (identification) against the truth
  [Table 5.5].

Nothing here asserts a time; the numbers go to docs/readme/overhead.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench.overhead_eval import Score, calibrate_sim, run_world, score  # noqa: E402
from fakes.overhead.testbed import Testbed  # noqa: E402
from fakes.overhead.world_file import OverheadWorld, load_world, world_from_dict  # noqa: E402
from vision.overhead.fleet import FleetConfig, FleetTracker  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
TOP_SPEED = 0.3  # m/s, the micro cars' top speed (seed 003, Table 3.2 R7)

# The seed's figures (seed 003, Tables 5.1-5.5), for the MOSSE and Kalman methods.
SEED = {
    "R1": "MOSSE 30 fps (camera-bound), Kalman 5.9 fps, 1-7 cars, RPi 3",
    "R2": "MOSSE TP 100 %, FN 0.3 %; Kalman TP 87.5 %",
    "R3": "MOSSE 8.34 mm, Kalman 5.59 mm; orientation 4.2-5.5 deg",
    "R4": "met by re-detection on loss",
    "R5": "unaffected (observed)",
    "R6": "unaffected by moderate changes (observed)",
    "R7": "MOSSE 0/0/0/4 %, Kalman 0/0/5/34 % losses at 25-100 %",
    "R8": "unaffected by projected hue (observed)",
    "R9": "duplicate hues and black/white cars tracked",
    "R10": "4.2-5.5 deg by colour (Table 5.5)",
}
SEED_COLOURS = {  # Table 5.5's car colours, as albedo [r, g, b]; seed error in degrees
    "black": ((30, 30, 32), 5.4), "orange": ((230, 120, 30), 4.7), "pink": ((235, 120, 170), 5.0),
    "green": ((40, 180, 60), 5.5), "yellow": ((220, 200, 40), 4.2), "white": ((235, 235, 230), 4.3),
    "blue": ((40, 60, 200), 4.7), "red": ((200, 40, 40), 4.4),
}


def pin_one_core() -> str:
    cv2.setNumThreads(1)
    try:
        cores = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cores[0]})
        return f"core {cores[0]}"
    except (AttributeError, OSError):
        return "not pinned"


def speed_table(world: OverheadWorld, frames: int) -> dict[int, dict]:
    """R1: tracker-only fps for the first k cars, frames rendered beforehand."""
    out = {}
    for k in range(1, len(world.cars) + 1):
        w = replace(world, cars=world.cars[:k])
        tb = Testbed(w)
        hom = calibrate_sim(tb)
        imgs = [tb.render(float(t), i) for i, t in enumerate(tb.times()[:frames])]
        truth = tb.truth(0.0)
        tr = FleetTracker(FleetConfig(car_length=w.car.length, car_width=w.car.width), hom, tb.size)
        tr.identify(imgs[0], [c.name for c in sorted(truth, key=lambda c: c.x)], 0.0)
        c0, w0 = time.process_time(), time.perf_counter()
        for i in range(1, len(imgs)):
            tr.step(imgs[i], i / tb.fps)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        n = len(imgs) - 1
        out[k] = {"cpu_fps": n / cpu, "wall_fps": n / wall, "cpu_ms": 1000 * cpu / n}
    return out


def velocity_table(frames: int) -> dict[int, dict]:
    """R7 (seed Table 5.4): one car at a fraction of top speed on a plain white projection."""
    out = {}
    for pct in (25, 50, 75, 100):
        w = world_from_dict({
            "duration": frames / 30.0, "seed": pct, "projector": {"plain": [255, 255, 255]},
            "cars": [{"name": "car", "colour": [200, 40, 40],
                      "path": {"type": "loop", "centre": [0.6, 0.45], "radii": [0.4, 0.3], "speed": TOP_SPEED * pct / 100}}]})
        s = score(run_world(w))
        out[pct] = {"losses_pct": 100.0 * s.losses / max(1, s.visible), "pos_mm": s.mean(s.pos)}
    return out


def orientation_table(steps: int) -> dict[str, float]:
    """R10 (seed Table 5.5): static orientation of one still car per colour at `steps` headings."""
    out = {}
    hom = calibrate_sim(Testbed(world_from_dict({})))  # every image below has the default camera
    for name, (rgb, _) in SEED_COLOURS.items():
        errs = []
        for k in range(steps):
            heading = math.radians(k * 360.0 / steps) - math.pi
            w = world_from_dict({"seed": k, "cars": [{"name": "car", "colour": list(rgb),
                                 "path": {"type": "still", "x": 0.3 + 0.6 * (k % 5) / 4, "y": 0.25 + 0.4 * (k % 3) / 2,
                                          "heading": heading}}]})
            tb = Testbed(w)
            t = 0.37 * k
            frame = tb.render(t, k)
            tr = FleetTracker(FleetConfig(car_length=w.car.length, car_width=w.car.width), hom, tb.size)
            rep = tr.identify(frame, ["car"], t)[0]
            errs.append(abs(math.degrees(math.atan2(math.sin(rep.heading - heading), math.cos(rep.heading - heading)))))
        out[name] = float(np.mean(errs))
    return out


def binned(run, key, bins) -> list[tuple[str, Score]]:
    return [(label, score(run, lambda i, tr, lo=lo, hi=hi: lo <= key(i, tr) < hi)) for label, lo, hi in bins]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--world", default=str(ROOT / "worlds/overhead/fleet7.yaml"))
    ap.add_argument("--quick", action="store_true", help="shorter runs (a smoke test of the table)")
    ap.add_argument("--json", default=None, help="also write every figure here")
    args = ap.parse_args(argv)
    pinned = pin_one_core()
    world = load_world(args.world)
    if args.quick:
        world = replace(world, duration=min(world.duration, 16.0))
    load = os.getloadavg()
    print(f"overhead benchmark: {args.world}, {len(world.cars)} cars, {world.camera.width}x{world.camera.height}, "
          f"{world.duration:.0f} s at {world.camera.fps:.0f} fps; tracker {pinned}, 1 OpenCV thread; "
          f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f} on {os.cpu_count()} cores")

    speed = speed_table(world, 100 if args.quick else 300)
    run = run_world(world)
    main_s = score(run)
    per_car = {c.name: score(run, lambda i, tr, n=c.name: tr.name == n) for c in world.cars}
    heading_bins = binned(run, lambda i, tr: math.degrees(tr.heading) % 360.0,
                          [(f"{a}-{a + 45}", a, a + 45) for a in range(0, 360, 45)])
    light_bins = binned(run, lambda i, tr: run.light[i], [("dim <0.9", 0.0, 0.9), ("normal", 0.9, 1.1), ("bright >1.1", 1.1, 9.0)])
    ep = world.projector.change_every
    epochs = int(math.ceil(world.duration / ep))
    scene_bins = binned(run, lambda i, tr: tr.t, [(f"scene {k}", k * ep, (k + 1) * ep) for k in range(epochs)])
    vel = velocity_table(150 if args.quick else 500)
    orient = orientation_table(12 if args.quick else 72)
    touching = sum(1 for truths in run.truths if any(
        math.hypot(a.x - b.x, a.y - b.y) < world.car.length + 0.005 for i, a in enumerate(truths) for b in truths[i + 1:]))

    def ok_acc(s: Score) -> bool:
        return s.tpr >= 0.95 and s.mean(s.pos) < 20.0 and s.mean(s.ang) < 10.0

    L = []
    fps7 = speed[len(world.cars)]["cpu_fps"]
    L.append(("R1", "7 cars >= 5 fps (seed); >= 200 fps on one core (issue)",
              " ".join(f"{k}:{v['cpu_fps']:.0f}" for k, v in speed.items()) + f" fps cpu; 7 cars wall {speed[len(world.cars)]['wall_fps']:.0f}",
              fps7 >= 200.0))
    min_tpr = min(s.tpr for s in per_car.values())
    L.append(("R2", "TP >= 95 % per car, FP <= 0.5 %", f"TP min {100 * min_tpr:.2f} % (all {100 * main_s.tpr:.2f} %), FP {100 * main_s.fpr:.3f} %",
              min_tpr >= 0.95 and main_s.fpr <= 0.005))
    vnoise = main_s.mean(main_s.vel_steady)
    L.append(("R3", "pos < 20 mm (issue: < 5), orient < 10 deg, vel noise < 5 mm/s",
              f"pos {main_s.mean(main_s.pos):.2f} mm (p95 {np.percentile(main_s.pos, 95):.2f}), orient {main_s.mean(main_s.ang):.2f} deg, "
              f"vel noise {vnoise:.2f} mm/s (all frames {main_s.mean(main_s.vel_all):.1f})",
              main_s.mean(main_s.pos) < 5.0 and main_s.mean(main_s.ang) < 10.0 and vnoise < 5.0))
    worst = max(main_s.reacquire) if main_s.reacquire else math.nan
    L.append(("R4", "hidden: right or 'not seen'; back within 1 s",
              f"{len(main_s.reacquire)} re-acquisitions, worst {worst:.2f} s; FP while hidden counted in R2",
              bool(main_s.reacquire) and worst <= 1.0))
    L.append(("R5", "accuracy unaffected by orientation (8 bins)",
              "worst bin: TP " + f"{100 * min(s.tpr for _, s in heading_bins):.1f} %, pos {max(s.mean(s.pos) for _, s in heading_bins):.2f} mm, "
              f"orient {max(s.mean(s.ang) for _, s in heading_bins):.2f} deg", all(ok_acc(s) for _, s in heading_bins)))
    L.append(("R6", "accuracy unaffected by light 0.8-1.25",
              "; ".join(f"{lab} TP {100 * s.tpr:.1f} % pos {s.mean(s.pos):.2f}" for lab, s in light_bins if s.reports),
              all(ok_acc(s) for _, s in light_bins if s.reports)))
    L.append(("R7", "tracks cars at up to 0.3 m/s",
              "losses " + "/".join(f"{v['losses_pct']:.1f}" for v in vel.values()) + " % at 25-100 %; "
              f"0.3 m/s pair TP {100 * min(per_car[n].tpr for n in ('red', 'green') if n in per_car):.1f} %",
              vel[100]["losses_pct"] <= 5.0))
    L.append(("R8", f"accuracy unaffected by {epochs} projected scenes",
              f"worst scene: TP {100 * min(s.tpr for _, s in scene_bins if s.reports):.1f} %, pos {max(s.mean(s.pos) for _, s in scene_bins if s.reports):.2f} mm",
              all(ok_acc(s) for _, s in scene_bins if s.reports)))
    bw = [per_car[n] for n in ("black", "white") if n in per_car]
    L.append(("R9", "identical, hue-less cars; no identity swap",
              f"black/white TP {'/'.join(f'{100 * s.tpr:.1f}' for s in bw)} %, pos {'/'.join(f'{s.mean(s.pos):.2f}' for s in bw)} mm; "
              f"swaps {main_s.swaps} over {touching} frames with touching cars",
              all(ok_acc(s) for s in bw) and main_s.swaps == 0))
    L.append(("R10", "orientation of stationary cars",
              "by colour " + " ".join(f"{k} {v:.1f}" for k, v in orient.items()) + f" deg; still cars in the run {main_s.mean(main_s.ang_still):.2f} deg",
              max(orient.values()) < 10.0 and main_s.mean(main_s.ang_still) < 10.0))

    print()
    print("Table 6.1 (ours on the simulated testbed, beside the seed's MOSSE/Kalman figures, Tables 5.1-5.5)")
    print(f"{'req':4} {'pass':4}  {'criterion':56}  measured")
    for rid, crit, meas, ok in L:
        print(f"{rid:4} {'Yes' if ok else 'NO':4}  {crit:56}  {meas}")
        print(f"{'':4} {'':4}  {'seed: ' + SEED[rid]:56}")
    print()
    print("per car:", ", ".join(f"{n} TP {100 * s.tpr:.1f} % pos {s.mean(s.pos):.2f} mm orient {s.mean(s.ang):.1f} deg" for n, s in per_car.items()))
    print("speed (tracker only):", ", ".join(f"{k} cars {v['cpu_ms']:.2f} ms cpu" for k, v in speed.items()))
    print("tracker:", run.tracker.stats)
    if args.json:
        Path(args.json).write_text(json.dumps({
            "world": args.world, "load_average": load, "speed": speed, "velocity": vel, "orientation": orient,
            "requirements": {rid: {"criterion": c, "measured": m, "pass": ok} for rid, c, m, ok in L}}, indent=2))
    return 0 if all(ok for *_, ok in L) else 1


if __name__ == "__main__":
    sys.exit(main())
