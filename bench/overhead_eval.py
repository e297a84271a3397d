"""Scoring the overhead tracker against the simulated testbed's ground truth (used by bench_overhead.py).

A run renders every frame of a world, identifies the cars on the first one
(the controller's list is the cars' names left to right, as the seed's
identification stage assumes), then steps the tracker. Only the tracker's
own call is timed (`time.process_time` around `identify`/`step`: CPU time
of this process, so other jobs on the machine weigh less, and rendering is
never inside it).

Per car and frame, against the truth (car length L):
- visible (no part under a hand): seen within L/2 is a true positive, not
  seen a false negative, seen farther than L/2 a false positive;
- wholly hidden: seen is a false positive (a guess), not seen is right;
- partly hidden: not scored for classification.
A seen report nearer another car's truth than its own, and off its own by
more than L/2, is an identity swap frame; a swap is counted each time a car
enters that state.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from fakes.overhead.testbed import Testbed, Truth
from fakes.overhead.world_file import OverheadWorld
from vision.overhead.calibrate import Board, Homography, from_chessboard
from vision.overhead.fleet import FleetConfig, FleetTracker
from vision.overhead.report import CarReport


def calibrate_sim(tb: Testbed) -> Homography:
    """The homography as the real stage finds it: the projected chessboard seen by the camera."""
    b = tb.world.board
    gray = cv2.cvtColor(tb.render_board(), cv2.COLOR_BGR2GRAY)
    return from_chessboard(gray, Board(b.squares_x, b.squares_y, b.square, tuple(b.origin)))


@dataclass
class Run:
    world: OverheadWorld
    truths: list[list[Truth]] = field(default_factory=list)
    reports: list[list[CarReport]] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    light: list[float] = field(default_factory=list)
    tracker: FleetTracker | None = None


def run_world(world: OverheadWorld, cfg: FleetConfig | None = None, frames: int | None = None,
              homography: Homography | None = None) -> Run:
    """Render, identify, track; the truth and the reports for every frame."""
    tb = Testbed(world)
    cfg = cfg or FleetConfig(car_length=world.car.length, car_width=world.car.width)
    hom = homography or calibrate_sim(tb)
    tracker = FleetTracker(cfg, hom, tb.size)
    times = tb.times()[:frames]
    run = Run(world, tracker=tracker)
    names: dict[str, str] = {}
    for i, t in enumerate(times):
        frame = tb.render(float(t), i)
        truth = tb.truth(float(t))
        c0 = time.process_time()
        if i == 0:
            order = [tr.name for tr in sorted(truth, key=lambda tr: tr.x)]
            reps = tracker.identify(frame, order, float(t))
        else:
            reps = tracker.step(frame, float(t))
        run.cpu.append(time.process_time() - c0)
        run.truths.append(truth)
        run.reports.append(sorted(reps, key=lambda r: r.name))
        run.light.append(tb.light(float(t)))
    return run


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass
class Score:
    tp: int = 0
    fn: int = 0
    fp: int = 0
    reports: int = 0
    pos: list[float] = field(default_factory=list)      # mm, true positives
    ang: list[float] = field(default_factory=list)      # deg, true positives
    ang_still: list[float] = field(default_factory=list)
    vel_steady: list[float] = field(default_factory=list)  # mm/s, |v - v_true| where the truth is steady
    vel_all: list[float] = field(default_factory=list)
    swap_frames: int = 0
    swaps: int = 0
    reacquire: list[float] = field(default_factory=list)  # s after a hidden car shows again
    losses: int = 0   # seed Table 5.4: not seen, or off by a car length or more, while visible
    visible: int = 0

    @property
    def tpr(self) -> float:
        return self.tp / max(1, self.tp + self.fn)

    @property
    def fpr(self) -> float:
        return self.fp / max(1, self.reports)

    def mean(self, xs: list[float]) -> float:
        return float(np.mean(xs)) if xs else math.nan


def score(run: Run, select=None) -> Score:
    """Score every frame (or those for which select(frame_index, truth) is true)."""
    L = run.world.car.length
    s = Score()
    names = [tr.name for tr in run.truths[0]]
    hidden_since: dict[str, float | None] = {n: None for n in names}
    back_at: dict[str, float | None] = {n: None for n in names}
    swapped: dict[str, bool] = {n: False for n in names}
    fps = run.world.camera.fps
    hist: dict[str, list[tuple[float, float]]] = {n: [] for n in names}
    for i, (truths, reps) in enumerate(zip(run.truths, run.reports)):
        by = {tr.name: tr for tr in truths}
        for r in reps:
            tr = by[r.name]
            hist[r.name].append((tr.vx, tr.vy))
            if select is not None and not select(i, tr):
                continue
            s.reports += 1
            err = math.hypot(r.x - tr.x, r.y - tr.y) if r.seen else math.inf
            # occlusion episodes (R4)
            if tr.covered > 0.0:
                hidden_since[r.name] = tr.t
                back_at[r.name] = None
            elif hidden_since[r.name] is not None:
                if back_at[r.name] is None:
                    back_at[r.name] = tr.t
                if r.seen and err < L / 2:
                    s.reacquire.append(tr.t - back_at[r.name])
                    hidden_since[r.name] = None
                    back_at[r.name] = None
            if tr.covered == 0.0:
                s.visible += 1
                if not r.seen or err >= L:
                    s.losses += 1
                if not r.seen:
                    s.fn += 1
                elif err < L / 2:
                    s.tp += 1
                    s.pos.append(err * 1000.0)
                    s.ang.append(abs(math.degrees(_wrap(r.heading - tr.heading))))
                    if tr.vx == 0.0 and tr.vy == 0.0:
                        s.ang_still.append(s.ang[-1])
                    dv = math.hypot(r.vx - tr.vx, r.vy - tr.vy) * 1000.0
                    s.vel_all.append(dv)
                    recent = hist[r.name][-int(fps):]
                    if len(recent) >= int(fps) and max(math.hypot(a - tr.vx, b - tr.vy) for a, b in recent) < 0.002:
                        s.vel_steady.append(dv)
                else:
                    s.fp += 1
            elif tr.covered == 1.0 and r.seen and err >= L / 2:
                s.fp += 1
            if r.seen and err >= L / 2:
                near = min((math.hypot(r.x - o.x, r.y - o.y), o.name) for o in truths)
                if near[1] != r.name:
                    s.swap_frames += 1
                    if not swapped[r.name]:
                        s.swaps += 1
                    swapped[r.name] = True
                    continue
            swapped[r.name] = False
    return s
