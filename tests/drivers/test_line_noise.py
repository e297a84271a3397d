"""Garbage on the wire is reported once per burst, naming the device (drivers/line_noise.py)."""

from __future__ import annotations

import logging

from hypothesis import given, strategies as st

from drivers.line_noise import NoiseReport

log = logging.getLogger("test.line_noise")


def test_a_burst_warns_once_naming_the_device_and_the_bytes(caplog) -> None:
    rep = NoiseReport("base-x", log, quiet=1.0)
    with caplog.at_level(logging.INFO, logger="test.line_noise"):
        for i in range(40):  # 2 s of garbage, a skip every 50 ms
            rep.skipped(7, i * 0.05)
        warnings = [r for r in caplog.records if r.levelno >= logging.WARNING]
        assert len(warnings) == 1 and "base-x" in warnings[0].getMessage() and "7" in warnings[0].getMessage()
        rep.poll(1.94 + 0.99)
        assert not any("clean again" in r.getMessage() for r in caplog.records)
        rep.poll(1.95 + 1.0)
        assert any("clean again" in r.getMessage() and "280" in r.getMessage() for r in caplog.records)
        rep.skipped(3, 10.0)  # a new burst warns again
        assert len([r for r in caplog.records if r.levelno >= logging.WARNING]) == 2
    assert rep.total == 283 and rep.bursts == 2


@given(st.lists(st.tuples(st.floats(0.0, 5.0), st.integers(0, 500)), max_size=60))
def test_warnings_never_outnumber_the_quiet_gaps(skips) -> None:
    rep = NoiseReport("dev", log, quiet=1.0)
    t, gaps, last = 0.0, 0, None
    for dt, n in skips:
        t += dt
        if n > 0:
            if last is None or t - last >= 1.0:
                gaps += 1
            last = t
        rep.skipped(n, t)
    assert rep.bursts == gaps
    assert rep.total == sum(n for _, n in skips)
