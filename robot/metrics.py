"""The run summary: how quickly the robot found the target, how well it held the distance, how often it lost it.

Figures come from the simulated world's ground truth when there is one
(`truth(now) -> (distance, bearing) or None`), otherwise from the percept.
Whether the target was in the picture and how fast it moved come from the
ground truth the simulated camera attaches to each frame (`Frame.truth`),
for the frame each tick used; on hardware those figures are null.
Distance is the range from the camera to the target's centre, the quantity
the behaviour holds. The JSON keys are a contract for outside tools; extend
them, never rename them.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from robot.loop import TickRecord

Truth = Callable[[float], "tuple[float, float] | None"]


# Lower edges (m/s) of the target-speed bins of `distance_error_by_target_speed`; the last is open-ended.
# 0.05 m/s separates a still target (a walking person's sway, a rolling ball settling) from a moving one.
SPEED_BINS = (0.0, 0.05, 0.2, 0.4, 0.6)


def _pct(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def _r(v: float | None, nd: int = 4) -> float | None:
    return None if v is None else round(float(v), nd)


@dataclass
class Metrics:
    """Collects one sample per tick; `summary()` turns them into the stable figures."""

    set_distance: float
    tolerance: float
    truth: Truth | None = None
    start: float | None = None  # the summary's time origin (world time 0 in simulation)
    first_tick: float | None = None  # when the loop first ran: the time to acquire counts from here
    acquired_at: float | None = None
    # 8 bytes a tick each (a robot left running for a day keeps ~14 MB, not ~110 MB of Python floats)
    distance_errors: array = field(default_factory=lambda: array("d"))
    bearing_errors: array = field(default_factory=lambda: array("d"))
    times_lost: int = 0
    longest_loss: float = 0.0
    _lost_since: float | None = None
    _open_loss: float | None = None  # s, a loss still running when the run finished
    _seen: bool = False
    last_time: float = 0.0
    last_record: TickRecord | None = None
    exit_reason: str = "running"
    final_distance_error: float | None = None
    states: dict[str, int] = field(default_factory=dict)
    ticks_seen: int = 0  # ticks whose percept had the followed target seen (not predicted)
    tick_count: int = 0
    view_ticks: int = 0  # ticks whose frame carried ground truth...
    in_view_ticks: int = 0  # ...and showed some of the target's pixels
    reacquire_times: list[float] = field(default_factory=list)  # s, each loss that ended with the target seen again
    # signed distance error (m) per tick, by the target's speed at the tick's frame (bins: SPEED_BINS)
    speed_bin_errors: list[array] = field(default_factory=lambda: [array("d") for _ in SPEED_BINS])

    def __call__(self, rec: TickRecord) -> None:
        now = rec.now
        if self.start is None:
            self.start = now
        if self.first_tick is None:
            self.first_tick = now
        self.last_time = now
        self.last_record = rec
        self.states[rec.state_name] = self.states.get(rec.state_name, 0) + 1
        target = rec.percept.followed if rec.percept is not None else None
        if target is not None and target.predicted:  # coasting on a prediction is not seeing it
            target = None
        self.tick_count += 1
        seen_truth = self._frame_truth(rec)
        if seen_truth is not None:
            self.view_ticks += 1
            self.in_view_ticks += seen_truth.pixels > 0
        if target is not None:
            self.ticks_seen += 1
            if self.acquired_at is None:
                self.acquired_at = now
            if self._lost_since is not None:
                self.longest_loss = max(self.longest_loss, now - self._lost_since)
                self.reacquire_times.append(now - self._lost_since)
                self._lost_since = None
        elif self.acquired_at is not None and self._lost_since is None:
            self._lost_since = now
            self.times_lost += 1
        if self.acquired_at is None:
            return
        measured = self.truth(now) if self.truth is not None else (
            (target.distance, target.bearing) if target is not None and target.distance is not None else None)
        if measured is None:
            return
        dist, bearing = measured
        self.final_distance_error = dist - self.set_distance
        self.distance_errors.append(abs(dist - self.set_distance))
        self.bearing_errors.append(abs(math.degrees(bearing)))
        if seen_truth is not None:
            k = max(i for i, lo in enumerate(SPEED_BINS) if seen_truth.speed >= lo)
            self.speed_bin_errors[k].append(dist - self.set_distance)

    @staticmethod
    def _frame_truth(rec: TickRecord) -> Any:
        """Ground truth of the scored target (the world's first) in the frame this tick used, if any."""
        truth = getattr(rec.frame, "truth", None) if rec.frame is not None else None
        targets = getattr(truth, "targets", None)
        return targets[0] if targets else None

    def _speed_bins(self) -> list[dict[str, Any]]:
        out = []
        for k, errs in enumerate(self.speed_bin_errors):
            if not errs:
                continue
            a = np.abs(np.asarray(errs))
            out.append({
                "speed_min_mps": SPEED_BINS[k],
                "speed_max_mps": SPEED_BINS[k + 1] if k + 1 < len(SPEED_BINS) else None,
                "samples": len(errs),
                "median_m": _r(np.median(a)),
                "p95_m": _r(np.percentile(a, 95)),
                "mean_signed_m": _r(np.mean(errs)),
                "within_tolerance_share": _r(float(np.mean(a <= self.tolerance))),
            })
        return out

    def finish(self, exit_reason: str) -> None:
        self.exit_reason = exit_reason
        if self._lost_since is not None:
            self.longest_loss = max(self.longest_loss, self.last_time - self._lost_since)
            self._open_loss = self.last_time - self._lost_since

    def summary(self, ticks: int, overruns: int, extra: dict[str, Any] | None = None) -> dict[str, Any]:
        d = self.distance_errors
        within = sum(1 for e in d if e <= self.tolerance) / len(d) if d else 0.0
        out: dict[str, Any] = {
            # from the first tick, not from assembly: opening the devices (imports, handshakes, a board's
            # boot) is not the behaviour's time to find the target; first_tick_s says how long that took
            "time_to_acquire_s": None if self.acquired_at is None else round(
                self.acquired_at - (self.first_tick if self.first_tick is not None else self.start or 0.0), 4),
            "first_tick_s": None if self.first_tick is None else round(self.first_tick - (self.start or 0.0), 4),
            "distance_error_m": {
                "mean": None if not d else round(float(np.mean(d)), 4),
                "median": None if not d else round(_pct(d, 50), 4),
                "p95": None if not d else round(_pct(d, 95), 4),
                "max": None if not d else round(float(np.max(d)), 4),
            },
            "within_tolerance_share": round(within, 4),
            "bearing_error_deg": {
                "median": None if not self.bearing_errors else round(_pct(self.bearing_errors, 50), 3),
                "p95": None if not self.bearing_errors else round(_pct(self.bearing_errors, 95), 3),
            },
            "times_lost": self.times_lost,
            "longest_loss_s": round(self.longest_loss, 4),
            "ticks": ticks,
            "overruns": overruns,
            "exit_reason": self.exit_reason,
            "final_distance_error_m": None if self.final_distance_error is None else round(self.final_distance_error, 4),
            "target_seen_share": round(self.ticks_seen / self.tick_count, 4) if self.tick_count else 0.0,
            "target_in_view_share": _r(self.in_view_ticks / self.view_ticks) if self.view_ticks else None,
            "reacquire_time_s": {
                "count": len(self.reacquire_times),
                "median": _r(_pct(self.reacquire_times, 50)),
                "worst": _r(max(self.reacquire_times, default=None)),
            },
            "loss_at_end_s": None if self._open_loss is None else round(self._open_loss, 4),
            "distance_error_by_target_speed": self._speed_bins(),
        }
        if extra:
            out.update(extra)
        return out


def format_summary(s: dict[str, Any]) -> str:
    """The short human summary printed at the end of `robot run`."""

    def f(v: Any, unit: str = "", nd: int = 2) -> str:
        return "n/a" if v is None else f"{v:.{nd}f}{unit}"

    de, be = s["distance_error_m"], s["bearing_error_deg"]
    lines = [f"exit: {s['exit_reason']}"]
    if "network" not in s:
        lines += _follow_lines(s, de, be, f)
    else:  # behaviour.type: navigate follows nobody: its distance lines would mean nothing (the JSON keeps them)
        n = s["network"]
        lines.append(f"network {n['network']}, robot {n['robot']}: heard {n['heard']} messages, sent {n['sent']}, "
                     f"rejected {n['rejected']}; arrived at {', '.join(n['arrived']) or 'no call'}"
                     + (f"; on route {'-'.join(n['route'])}" if n["route"] else ""))
    lines += [
        f"ticks: {s['ticks']}, overrun: {s['overruns']}",
    ]
    if "time_factor" in s:
        lines.append(f"simulated {f(s.get('sim_time_s'), ' s', 1)} in {f(s.get('wall_time_s'), ' s', 1)} "
                     f"wall ({f(s['time_factor'], 'x', 1)} real time)")
    return "\n".join(lines)


def _follow_lines(s: dict[str, Any], de: dict, be: dict, f: Callable[..., str]) -> list[str]:
    lines = [
        f"time to first acquisition: {f(s['time_to_acquire_s'], ' s')}",
        f"distance error while following: mean {f(de['mean'], ' m')}, median {f(de['median'], ' m')}, "
        f"p95 {f(de['p95'], ' m')}, worst {f(de['max'], ' m')}; within tolerance {s['within_tolerance_share'] * 100:.0f} %",
        f"bearing error: median {f(be['median'], ' deg', 1)}, p95 {f(be['p95'], ' deg', 1)}",
        f"times lost: {s['times_lost']} (longest {f(s['longest_loss_s'], ' s')})",
    ]
    if "reacquire_time_s" in s:
        ra = s["reacquire_time_s"]
        view = s.get("target_in_view_share")
        lines.append(f"target seen {s['target_seen_share'] * 100:.0f} % of ticks"
                     + ("" if view is None else f", in view {view * 100:.0f} %")
                     + f"; re-acquired {ra['count']}x: median {f(ra['median'], ' s')}, worst {f(ra['worst'], ' s')}")
        for b in s.get("distance_error_by_target_speed", []):
            top = "" if b["speed_max_mps"] is None else f"-{b['speed_max_mps']:.2f}"
            lines.append(f"  target at {b['speed_min_mps']:.2f}{top} m/s ({b['samples']} samples): distance error "
                         f"median {f(b['median_m'], ' m')}, mean signed {f(b['mean_signed_m'], ' m', 3)}, "
                         f"within tolerance {b['within_tolerance_share'] * 100:.0f} %")
    return lines


class StopLatency:
    """Ground truth for the obstacle stop: time from an obstacle coming into reach to the stop command going out.

    Every simulated step, while the body moves forward, it asks the world
    whether the body touches something ahead, or whether any of the base's
    own range sensors (their mountings come with each BaseState) pointing
    within `cone_deg` of the heading would truly read under `stop_distance`.
    The first tick after that onset whose command has no forward speed ends
    the event; the worst latency is `stop_latency_s`. It therefore includes
    the sensor's own report delay (a Pioneer's SIP comes every 100 ms).
    """

    def __init__(self, world: Any, stop_distance: float, cone_deg: float) -> None:
        self.world = world
        self.stop_distance = stop_distance
        self.cone = math.radians(cone_deg)
        self.mounts: tuple = ()
        self.onset: float | None = None
        self.latencies: list[float] = []
        self._moving_at = -math.inf
        self._armed = True

    def hazard(self) -> bool:
        b = self.world.body
        if any(abs(a) < math.pi / 2 for a in self.world.contacts()):
            return True
        clearance = getattr(self.world, "clearance", None)
        if clearance is not None and self.mounts:
            reach = max(math.hypot(r.x, r.y) for r in self.mounts)
            if clearance() > self.stop_distance + reach:
                return False  # nothing within reach of any sensor: no ray can read under stop_distance
        c, s = math.cos(b.theta), math.sin(b.theta)
        for r in self.mounts:
            if abs(math.remainder(r.angle, 2 * math.pi)) > self.cone:
                continue
            x, y = b.x + r.x * c - r.y * s, b.y + r.x * s + r.y * c
            d = self.world.raycast(x, y, b.theta + r.angle, r.max_range)
            if d is not None and d < self.stop_distance:
                return True
        return False

    def on_step(self, now: float) -> None:
        if self.world.body.v > 0.02:
            self._moving_at = now
        # moving just now counts: a firmware's bump-stall (P2OS) halts the wheels in the step of the contact
        moving = now - self._moving_at <= 0.2
        if self.onset is not None:
            return
        hazard = moving and self.hazard()
        if hazard and self._armed:
            self.onset = now
            self._armed = False
        elif not hazard:
            self._armed = True  # the last event has cleared: a new one may start

    def on_tick(self, rec: TickRecord) -> None:
        if rec.base.ranges:
            self.mounts = rec.base.ranges
        if self.onset is not None and rec.command.v <= 1e-3:
            self.latencies.append(rec.now - self.onset)
            self.onset = None

    @property
    def worst(self) -> float | None:
        return round(max(self.latencies), 4) if self.latencies else None
