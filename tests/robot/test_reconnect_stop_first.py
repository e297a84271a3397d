"""A base cable pulled while driving and put back: what first reaches the board is neutral, and so is
everything until the loop has fresh inputs again (the real MAVLink driver, the fake board over the pty, the
loop ticking in lockstep as the fault soak's supervisor does).

Shorter than the board's heartbeat timeout (3 s) the session never declared the board lost and keeps
refreshing its pulses; longer, it held neutral and re-arms. Either way the pulses it refreshes after the
cable is back must be the loop's stop, not the drive from before the cable was pulled.
"""

from __future__ import annotations

import pytest

from core.errors import SafetyStop
from robot.assemble import build_robot
from robot.config import load_config


@pytest.mark.parametrize("out_s", [2.0, 4.0])
def test_after_a_cable_is_put_back_the_first_pulses_are_neutral(out_s: float) -> None:
    robot = build_robot(load_config("configs/pwm.yaml", ["fake=true"]), seed=0)
    with robot:
        runner, clock = robot.runner, robot.clock
        link = next(lk for lk in runner.links if runner.link_device.get(id(lk)) == "base")
        board = link.core
        loop = robot.make_loop()
        period = loop.limits.period
        records: list = []

        def ticks(seconds: float) -> None:
            for _ in range(round(seconds / period)):
                runner.run_until(clock.now() + period)
                try:
                    records.append(loop.tick(clock.now()))
                except SafetyStop:
                    records.append(None)

        ticks(3.0)
        assert any(abs(x) > 0.05 for x in board.commanded_wheels(clock.now())), "driving before the cut"
        link.cut = True
        ticks(out_s)
        assert None in records[-round(out_s / period):]  # the loop stopped on the silent base
        link.cut = False
        t_back = clock.now()
        n_back = len(records)
        ticks(2.0)
        after = records[n_back:]
        released = next(i for i, r in enumerate(after) if r is not None and r.held is None)
        t_free = after[released].now
        neutral = robot.base.session.neutral
        overrides = [(t, f) for t, k, f in board.received if k == "RC_CHANNELS_OVERRIDE" and t >= t_back]
        assert overrides, "nothing reached the board after the cable went back"
        first_t, first = overrides[0]
        assert first_t <= t_back + period + 0.02  # the next tick's stop (or the refresh) is the first thing
        held = [f for t, f in overrides if t < t_free]
        assert held and all(f[f"chan{ch}_raw"] == us for f in held for ch, us in neutral.items()), held[:3]
        assert any(abs(x) > 0.05 for x in board.commanded_wheels(clock.now())), "following again"
