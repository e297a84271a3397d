"""A controller stub: the other computer of seed 003's testbed, as the tests need it.

It speaks the link's key expressions (docs/readme/overhead.md, "The
controller link") from the document, not from the tracker's code: asks for
calibration, sends the ordered car names, and collects every report
published under `P/car/*`. Waits are bounded: a query is retried until the
peers have connected or `timeout` passes.
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any, Sequence


class ControllerStub:
    def __init__(self, prefix: str, connect: Sequence[str]) -> None:
        import zenoh
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
        self.prefix = prefix.rstrip("/")
        self.session = zenoh.open(conf)
        self._lock = threading.Lock()
        self.reports: list[dict] = []
        self._sub = self.session.declare_subscriber(f"{self.prefix}/car/*", self._on_report)

    def _on_report(self, sample: Any) -> None:
        body = json.loads(sample.payload.to_bytes())
        with self._lock:
            self.reports.append(body)

    def _ask(self, what: str, payload: bytes | None, timeout: float) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for reply in self.session.get(f"{self.prefix}/{what}", payload=payload, timeout=min(5.0, timeout)):
                if reply.ok is not None:
                    return json.loads(reply.ok.payload.to_bytes())
            time.sleep(0.05)  # not connected yet: no queryable answered
        raise TimeoutError(f"controller stub: no answer to {self.prefix}/{what} within {timeout} s")

    def calibrate(self, timeout: float = 10.0) -> dict:
        return self._ask("calibrate", None, timeout)

    def identify(self, names: Sequence[str], timeout: float = 10.0) -> dict:
        return self._ask("identify", json.dumps(list(names)).encode(), timeout)

    def send_raw_identify(self, payload: bytes, timeout: float = 10.0) -> dict:
        return self._ask("identify", payload, timeout)

    def wait_reports(self, n: int, timeout: float = 10.0) -> list[dict]:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                if len(self.reports) >= n:
                    return list(self.reports)
            time.sleep(0.02)
        with self._lock:
            return list(self.reports)

    def close(self) -> None:
        self._sub.undeclare()
        self.session.close()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the controller's side once and print every answer as one JSON object (tests run it as a process).

    A separate process, because Zenoh's runtime threads outlive a closed
    session, and a test process that later forks (robot scenarios) must not
    carry them.
    """
    import argparse

    ap = argparse.ArgumentParser(prog="python -m fakes.overhead.controller")
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--connect", required=True, help="the tracker's endpoint, e.g. tcp/127.0.0.1:7448")
    ap.add_argument("--names", required=True, help="comma-separated car names, left to right")
    ap.add_argument("--reports", type=int, default=10, help="wait for this many reports")
    ap.add_argument("--timeout", type=float, default=20.0)
    args = ap.parse_args(argv)
    names = args.names.split(",")
    ctl = ControllerStub(args.prefix, [args.connect])
    try:
        out = {"identify_first": ctl.identify(names, args.timeout),
               "bad_payload": ctl.send_raw_identify(b"not json", args.timeout),
               "calibrate": ctl.calibrate(args.timeout),
               "wrong_count": ctl.identify(names[:1], args.timeout),
               "identify": ctl.identify(names, args.timeout)}
        out["reports"] = ctl.wait_reports(args.reports, args.timeout)
    finally:
        ctl.close()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
