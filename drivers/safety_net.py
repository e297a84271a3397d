"""The process-wide safety net: whatever ends the process, every open base and head is stopped and closed.

Why: the loop stops the robot on every path it sees, but `robot drive`, a
bench script or a REPL session can end outside the loop (an uncaught
exception, SIGTERM from a supervisor, a plain `exit()` with a base still
driving), and a base left on its last command drives on until its firmware
watchdog trips, if it has one.

Every device that can move (it has a `stop()`) registers itself when it is
opened (`Device.open` calls `watch`). Registration holds only a weak
reference, so a device that was closed or garbage-collected drops out. The
net fires on:

- interpreter exit (`atexit`): normal exit, `sys.exit`, an uncaught
  exception after its traceback;
- an uncaught exception (`sys.excepthook`): the motors are stopped before
  the traceback is printed (in an interactive session they are stopped but
  left open, so the session can go on using them);
- SIGTERM, when nobody else handles it: the handler raises `SystemExit(143)`
  in the main thread, so the program's own `finally`/`with` blocks run (they
  release the driver's locks, then close the devices, stopping them) and the
  exit hook stops and closes whatever is still open. The handler itself
  never writes to a port: the signal may have interrupted the main thread
  half-way through a write, holding the port's lock.

Ctrl-C needs nothing of its own: Python's `KeyboardInterrupt` unwinds the
same way. Each device is stopped and closed by the net at most once: it is
taken out of the registry under a lock before it is touched.
"""

from __future__ import annotations

import atexit
import logging
import signal
import sys
import threading
import weakref
from typing import Any, Callable

log = logging.getLogger(__name__)

_lock = threading.RLock()
_devices: dict[int, weakref.ref] = {}
_hooks = {"atexit": False, "excepthook": False, "sigterm": False}
_previous_excepthook: Callable[..., Any] | None = None

SIGTERM_EXIT = 128 + signal.SIGTERM  # the shell's status for a process ended by SIGTERM


def watch(device: Any) -> None:
    """Register an open device that can move; devices without `stop()` (cameras, speakers) are ignored."""
    if not callable(getattr(device, "stop", None)):
        return
    key = id(device)

    def _gone(_ref: weakref.ref, key: int = key) -> None:
        with _lock:
            if _devices.get(key) is _ref:
                del _devices[key]

    with _lock:
        _devices[key] = weakref.ref(device, _gone)
    install()


def watched() -> list[Any]:
    """The registered devices that are still open, in the order they were opened."""
    with _lock:
        devs = [r() for r in _devices.values()]
    return [d for d in devs if d is not None and not getattr(d, "closed", False)]


def stop_all(reason: str, close: bool = True) -> list[str]:
    """Stop every open registered device, then (with `close`) close each; returns the names handled.

    All stops go out before any close, because a close may take a while
    (threads to join, ports to release) and every motor should have its
    stop first. With `close`, each device leaves the registry before it is
    touched, so two triggers racing (a signal during exit) handle it once.
    """
    with _lock:
        devs = watched()
        if close:
            for d in devs:
                _devices.pop(id(d), None)
    names = [str(getattr(d, "name", type(d).__name__)) for d in devs]
    for d, name in zip(devs, names):
        try:
            d.stop()
        except Exception as exc:  # a dead device must not keep the others from stopping
            log.error("safety net: %s: stop failed (%s)", name, exc)
    if close:
        for d, name in zip(devs, names):
            try:
                d.close()
            except Exception as exc:
                log.error("safety net: %s: close failed (%s)", name, exc)
    if names:
        log.warning("safety net (%s): %s %s", reason, "stopped and closed" if close else "stopped", ", ".join(names))
    return names


def _at_exit() -> None:
    stop_all("interpreter exit")


def _excepthook(exc_type: type[BaseException], exc: BaseException, tb: Any) -> None:
    interactive = hasattr(sys, "ps1") or bool(sys.flags.interactive)
    try:
        stop_all(f"uncaught {exc_type.__name__}", close=not interactive)
    finally:
        (_previous_excepthook or sys.__excepthook__)(exc_type, exc, tb)


def _on_sigterm(signum: int, _frame: Any) -> None:
    raise SystemExit(SIGTERM_EXIT)


def install() -> None:
    """Install the exit hook, the exception hook and (from the main thread, if SIGTERM is unhandled) its handler.

    Idempotent; `watch` calls it, so a program never needs to. SIGTERM is
    only taken when its handler is still the default: a program (or `robot
    run`) that handles it itself keeps its own handler.
    """
    global _previous_excepthook
    with _lock:
        if not _hooks["atexit"]:
            atexit.register(_at_exit)
            _hooks["atexit"] = True
        if not _hooks["excepthook"]:
            _previous_excepthook = sys.excepthook
            sys.excepthook = _excepthook
            _hooks["excepthook"] = True
        if not _hooks["sigterm"] and threading.current_thread() is threading.main_thread():
            try:
                if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, None):
                    signal.signal(signal.SIGTERM, _on_sigterm)
                    _hooks["sigterm"] = True
            except (ValueError, OSError):  # no signals here (an embedded interpreter)
                pass


__all__ = ["SIGTERM_EXIT", "install", "stop_all", "watch", "watched"]
