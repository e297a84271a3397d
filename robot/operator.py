"""What `robot run --record/--view` attach to a loop: the recorder and the operator page, both tick observers.

Kept out of robot/run.py so the run's own logic stays the loop's: `attach`
adds observers (and, for the page, a stop latch around the behaviour) and
returns one `close()` to call after the robot is closed.
"""

from __future__ import annotations

import logging
from typing import Any, Callable

log = logging.getLogger(__name__)


def attach(robot: Any, loop: Any, record: str | None = None, view: str | None = None,
           record_format: str = "png") -> Callable[[], None]:
    """Add the requested observers to `loop`; the returned function flushes and closes them (never raises)."""
    closers: list[Callable[[], None]] = []
    if record:
        _need("mcap", "--record", "record")
        _need("foxglove_schemas_protobuf", "--record", "record")
        from robot.record import close_recorder, open_recorder

        rec = open_recorder(record, robot, loop, image_format=record_format)
        loop.observers.append(rec)
        closers.append(lambda: close_recorder(rec))

    def close() -> None:
        for c in reversed(closers):
            try:
                c()
            except Exception as exc:
                log.error("closing %s: %s", c, exc)

    if view:
        try:
            _need("aiohttp", "--view", "view")
            from robot.view.server import open_view

            page = open_view(view, robot, loop)
        except BaseException:
            close()  # a recording already started is finished properly, not left without its footer
            raise
        closers.append(page.close)
    return close


def _need(module: str, flag: str, extra: str) -> None:
    """A missing optional library is a user-fixable error, named with the extra that brings it."""
    import importlib.util

    from core.errors import ConfigError

    if importlib.util.find_spec(module) is None:
        raise ConfigError(f"{flag} needs the `{extra}` extra ({module} is not installed): "
                          f"pip install -e '.[{extra}]'")


__all__ = ["attach"]
