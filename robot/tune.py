"""`robot tune CONFIG`: model each control loop from the config, discretise at the loop rate, print its margins.

Models (linear, small-signal; limits ignored), each with the loop's total
delay D in ticks (one camera frame plus one tick of processing, rounded up):

- camera pan / tilt (PTZ platforms): the head moves by the controller's
  output each tick, seed 000 style: P(z) = z^-(D+1) / (z - 1) (one tick more
  for the command to reach the head and the head to move), with per-tick
  PID gains C(z) = kp + ki z/(z-1) + kd (z-1)/z;
- base turn: the body's turn rate follows the command with a first-order
  lag whose time constant is max_w / max_angular_accel (the time the
  acceleration limit takes to reach full rate), heading integrates it:
  G(s) = 1 / (s (tau s + 1)), zero-order-hold discretised, times z^-D;
  continuous-time PID gains discretised with backward differences; on a
  PTZ platform the body loop is `head_return_gain` acting on the head's pan;
- distance: the range closes at the commanded speed, with the lag
  max_v / max_accel; the same plant shape as the turn.

Printed per loop: gain and phase margins, crossover, and overshoot and
settling time of the closed loop's step response.
"""

from __future__ import annotations

import math
import sys
import warnings
from dataclasses import dataclass
from typing import TextIO

import control as ct
import numpy as np

from behaviours.pid import PidGains
from core.errors import ConfigError
from robot.config import RobotConfig, load_config


@dataclass(frozen=True)
class LoopReport:
    name: str
    stable: bool
    gain_margin_db: float
    phase_margin_deg: float
    crossover_hz: float
    overshoot_pct: float
    settling_s: float
    delay_ticks: int


def _tf(num, den, dt):
    return ct.tf(np.asarray(num, float), np.asarray(den, float), dt)


def _delay(dt: float, ticks: int):
    return _tf([1.0], [1.0] + [0.0] * ticks, dt) if ticks > 0 else _tf([1.0], [1.0], dt)


def delay_ticks(cfg: RobotConfig) -> int:
    dt = 1.0 / cfg.loop.rate
    fps = getattr(cfg.camera, "fps", cfg.loop.rate)
    return max(1, math.ceil((1.0 / fps + dt) / dt - 1e-9))


def per_tick_pid(g: PidGains, dt: float):
    return _tf([g.kp], [1.0], dt) + _tf([g.ki, 0.0], [1.0, -1.0], dt) + _tf([g.kd, -g.kd], [1.0, 0.0], dt)


def continuous_pid(g: PidGains, dt: float):
    return (_tf([g.kp], [1.0], dt) + _tf([g.ki * dt, 0.0], [1.0, -1.0], dt)
            + _tf([g.kd / dt, -g.kd / dt], [1.0, 0.0], dt))


def lagged_integrator(tau: float, dt: float):
    s = ct.tf([1.0], [tau, 1.0, 0.0]) if tau > 0 else ct.tf([1.0], [1.0, 0.0])
    return ct.c2d(s, dt, method="zoh")


def analyse(name: str, open_loop, dt: float, ticks: int) -> LoopReport:
    closed = ct.feedback(open_loop, 1)
    poles = closed.poles()
    stable = bool(np.all(np.abs(poles) < 1.0 - 1e-9))
    with warnings.catch_warnings():  # python-control falls back to a frequency-response method and says so
        warnings.simplefilter("ignore", UserWarning)
        gm, pm, _wg, wp = ct.margin(open_loop)
    gm_db = float(20 * math.log10(gm)) if gm and np.isfinite(gm) and gm > 0 else math.inf
    if stable:
        info = ct.step_info(closed, T=np.arange(0, 60.0, dt))
        over, settle = float(info["Overshoot"]), float(info["SettlingTime"])
    else:
        over, settle = math.inf, math.inf
    return LoopReport(name, stable, gm_db, float(pm) if np.isfinite(pm) else math.inf,
                      float(wp) / (2 * math.pi) if np.isfinite(wp) else 0.0, over, settle, ticks)


def analyse_config(cfg: RobotConfig) -> list[LoopReport]:
    """Every loop the config's behaviour closes."""
    b = cfg.behaviour
    if b.type != "follow":
        raise ConfigError(f"behaviour.type: {b.type}: robot tune analyses the follow behaviour's loops; "
                          "expected behaviour.type: follow")
    dt = 1.0 / cfg.loop.rate
    d = delay_ticks(cfg)
    D = _delay(dt, d)
    reports = []
    has_head = cfg.pantilt.type != "none"
    max_w, max_v = b.max_w, b.max_v
    ang_acc = min(b.max_angular_accel, getattr(cfg.base, "max_angular_accel", math.inf))
    acc = min(b.max_accel, getattr(cfg.base, "max_accel", math.inf))
    tau_w = max_w / ang_acc if math.isfinite(ang_acc) else 0.0
    tau_v = max_v / acc if math.isfinite(acc) else 0.0
    if has_head:
        # one tick more: the command still has to cross the head's serial link and the head to move
        dh = d + 1
        head = _tf([1.0], [1.0, -1.0], dt) * _delay(dt, dh)
        reports.append(analyse("camera pan", per_tick_pid(b.pan, dt) * head, dt, dh))
        if b.track_tilt:
            reports.append(analyse("camera tilt", per_tick_pid(b.tilt, dt) * head, dt, dh))
        reports.append(analyse("base turn (head return)", _tf([b.head_return_gain], [1.0], dt)
                               * lagged_integrator(tau_w, dt), dt, 0))
    else:
        reports.append(analyse("base turn", continuous_pid(b.turn, dt) * lagged_integrator(tau_w, dt) * D, dt, d))
    reports.append(analyse("distance", continuous_pid(b.distance_pid, dt) * lagged_integrator(tau_v, dt) * D, dt, d))
    return reports


def format_reports(cfg: RobotConfig, reports: list[LoopReport]) -> str:
    lines = [f"{cfg.source}: loop {cfg.loop.rate:g} Hz, delay {reports[0].delay_ticks if reports else 0} tick(s)",
             f"{'loop':<26}{'stable':>7}{'GM dB':>8}{'PM deg':>8}{'xover Hz':>10}{'overshoot %':>13}{'settle s':>10}"]
    for r in reports:
        lines.append(f"{r.name:<26}{'yes' if r.stable else 'NO':>7}{r.gain_margin_db:>8.1f}{r.phase_margin_deg:>8.1f}"
                     f"{r.crossover_hz:>10.2f}{r.overshoot_pct:>13.1f}{r.settling_s:>10.2f}")
    return "\n".join(lines)


def tune(path: str | None, overrides: list[str], out: TextIO | None = None) -> int:
    out = out or sys.stdout
    cfg = load_config(path, overrides)
    reports = analyse_config(cfg)
    print(format_reports(cfg, reports), file=out)
    weak = [r.name for r in reports if not r.stable or r.phase_margin_deg < 45.0]
    if weak:
        print(f"warning: below 45 deg phase margin or unstable: {', '.join(weak)}", file=out)
    return 0 if all(r.stable for r in reports) else 1
