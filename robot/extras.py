"""Which optional extra (pyproject's optional-dependencies) brings a missing library, as one user-facing line.

A robot with a Kobuki never needs pymavlink, and `robot tune` is the only
command that needs python-control, so both are extras. When a config or a
command needs one that is not installed, the user is told which extra to
install rather than shown an ImportError.
"""

from __future__ import annotations

import contextlib
from typing import Iterator

# top-level module -> the extra that installs it
EXTRA_OF = {"pymavlink": "mavlink", "pyrealsense2": "realsense", "control": "tune",
            "mcap": "record", "foxglove_schemas_protobuf": "record", "aiohttp": "view", "matplotlib": "plot",
            "zenoh": "network"}


def install_hint(extra: str) -> str:
    return f"pip install -e '.[{extra}]' in the checkout, or pip install 'robot-follow[{extra}]'"


def missing_extra(what: str, exc: ImportError) -> str | None:
    """'WHAT needs the `X` extra (LIB is not installed): pip install ...', or None if no extra brings LIB."""
    lib = (exc.name or "").split(".")[0]
    extra = EXTRA_OF.get(lib)
    if extra is None:
        return None
    return f"{what} needs the `{extra}` extra ({lib} is not installed): {install_hint(extra)}"


@contextlib.contextmanager
def needs_extra(what: str, error: type[Exception]) -> Iterator[None]:
    """Imports inside turn an ImportError an extra would cure into `error` with the install line; others pass."""
    try:
        yield
    except ImportError as exc:
        message = missing_extra(what, exc)
        if message is None:
            raise
        raise error(message) from None
