"""A progress bar with a time estimate for long work (`robot track`, `robot scenarios`, the benches), on a terminal only.

Why: a video or twenty simulated worlds take minutes, and a silent
terminal looks hung. But a bar is noise in a pipe, a log file or CI, so it
is drawn only when its stream (standard error by default) is a terminal;
anywhere else nothing at all is written. tqdm draws it (rate, elapsed and
remaining time when the total is known); log lines printed while a bar is
up go above it instead of through it.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from typing import IO, Any, Iterator


def is_terminal(stream: IO[str] | None) -> bool:
    """Whether a bar on this stream would be seen by a person (a closed or odd stream counts as not)."""
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False


def _size(stream: IO[str]) -> tuple[int, int]:
    """(columns, lines) the terminal reports; 0 where it reports none."""
    try:
        size = os.get_terminal_size(stream.fileno())
        return size.columns, size.lines
    except (AttributeError, ValueError, OSError):
        return 0, 0


@contextlib.contextmanager
def progress(total: int | None, desc: str, unit: str = "it", stream: IO[str] | None = None) -> Iterator[Any]:
    """A tqdm bar to `.update(n)`: drawn on a terminal, silent (and free) elsewhere.

    `total` None (a live camera, a stream of unknown length) shows the count
    and the rate without an estimate.
    """
    from tqdm import tqdm
    from tqdm.contrib.logging import logging_redirect_tqdm

    stream = sys.stderr if stream is None else stream
    shown = is_terminal(stream)
    columns, lines = _size(stream) if shown else (0, 0)
    # a terminal that reports no size (a bare pty, some CI consoles) gets no bar at all from tqdm: 80 x 24 then
    sized = columns > 0 and lines > 0
    bar = tqdm(total=total, desc=desc, unit=unit, file=stream, disable=not shown, leave=False, mininterval=0.2,
               dynamic_ncols=sized, ncols=None if sized else 80, nrows=None if sized else 24)
    try:
        if shown:
            with logging_redirect_tqdm(loggers=[logging.getLogger()], tqdm_class=tqdm):
                yield bar
        else:
            yield bar
    finally:
        bar.close()
