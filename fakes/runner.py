"""Runners for sans-I/O firmware fakes: lockstep on a pty, or real time on a pty, TCP or UDP.

A firmware fake is a core object fed bytes and the time, returning the
packets it would have sent by then (docs/design.md, "Time and I/O"):

    core.feed(data: bytes, now: float) -> None
    core.poll(now: float) -> list[bytes]   # each item one packet (one datagram on UDP)

The same core then serves a deterministic lockstep simulation (the runner
calls `LockstepLink.poll(now)` once per simulated step), a pseudo-terminal
for a driver under test, or a TCP/UDP port for an outside client (ARIA,
kobuki_core, a ground station) in real time.
"""

from __future__ import annotations

import logging
import os
import select
import socket
import threading
from typing import Callable, Protocol

from core.clock import Clock, RealClock
from drivers.pty_pair import PtyPair

log = logging.getLogger(__name__)


class FirmwareCore(Protocol):
    def feed(self, data: bytes, now: float) -> None: ...

    def poll(self, now: float) -> list[bytes]: ...


class LockstepLink:
    """One fake on the device end of a pty, serviced once per simulated step."""

    def __init__(self, core: FirmwareCore, pair: PtyPair) -> None:
        self.core = core
        self.pair = pair
        self.alive = True
        self.muted = False  # a frozen device: it still listens, but sends nothing
        self.cut = False  # a serial cable pulled out (and later put back): bytes either way are lost

    def poll(self, now: float) -> None:
        if not self.alive:
            # cable pulled: the firmware runs on (its watchdog stops the motors), nobody hears it
            self.core.poll(now)
            return
        data = self.pair.read()
        if data and not self.cut:
            self.core.feed(data, now)
        packets = self.core.poll(now)
        if self.muted or self.cut:
            return
        for packet in packets:
            self.pair.write(packet)

    def inject(self, data: bytes) -> None:
        """Line noise: raw bytes towards the driver, between (or inside) the firmware's own packets."""
        if self.alive and not self.cut:
            self.pair.write(data)

    def hang_up(self) -> None:
        """Pull the cable: close the device end."""
        self.alive = False
        self.pair.hang_up()


class RealTimeServer:
    """Serve one core at a time in real time on a pty, a TCP port or a UDP port, in a thread.

    `core_factory()` builds a fresh core per TCP connection (a robot
    controller resets its session when the client reconnects), unless
    `shared` is set: then one core serves every TCP client, several at once,
    as a network camera keeps its head, zoom and power whoever connects. A
    shared core that tracks its clients (`feed_from` / `poll_to`, as for UDP)
    gets each client's bytes tagged with its address and its replies go to
    that client only; replies it addresses to no one go to every client.
    Listeners bind to 127.0.0.1 unless told otherwise.
    """

    def __init__(self, core_factory: Callable[[], FirmwareCore], *, tcp: int | None = None,
                 udp: int | None = None, pty: bool = False, host: str = "127.0.0.1",
                 clock: Clock | None = None, tick: float = 0.002, shared: bool = False) -> None:
        if sum(x is not None and x is not False for x in (tcp, udp, pty or None)) != 1:
            raise ValueError("RealTimeServer: give exactly one of tcp=, udp= or pty=True")
        self.core_factory = core_factory
        self.shared = shared
        self.core: FirmwareCore | None = None  # the shared core, once serving
        self.clock = clock or RealClock()
        self.tick = tick
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.pair: PtyPair | None = None
        self.sock: socket.socket | None = None
        self.kind = "tcp" if tcp is not None else "udp" if udp is not None else "pty"
        if self.kind == "pty":
            self.pair = PtyPair()
        elif self.kind == "tcp":
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.sock.bind((host, tcp))
            self.sock.listen(8 if shared else 1)
        else:
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.bind((host, udp))

    @property
    def address(self) -> str:
        """Where a client should connect, as a port string or connection string."""
        if self.pair is not None:
            return self.pair.slave_path
        host, port = self.sock.getsockname()[:2]
        return f"socket://{host}:{port}" if self.kind == "tcp" else f"udp://{host}:{port}"

    @property
    def port(self) -> int | None:
        return None if self.sock is None else self.sock.getsockname()[1]

    def start(self) -> "RealTimeServer":
        self._thread = threading.Thread(target=self.serve_forever, name=f"fake-{self.kind}", daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        if self.pair is not None:
            self.pair.close()
        if self.sock is not None:
            self.sock.close()

    def serve_forever(self) -> None:
        try:
            if self.kind == "pty":
                self._serve_pty()
            elif self.kind == "tcp" and self.shared:
                self._serve_tcp_shared()
            elif self.kind == "tcp":
                self._serve_tcp()
            else:
                self._serve_udp()
        except Exception:  # a fake must never die silently
            log.exception("fake %s server failed", self.kind)

    def _serve_pty(self) -> None:
        core = self.core_factory()
        fd = self.pair.master_fd
        while not self._stop.is_set():
            select.select([fd], [], [], self.tick)
            data = self.pair.read()
            now = self.clock.now()
            if data:
                core.feed(data, now)
            for packet in core.poll(now):
                try:
                    self.pair.write(packet)
                except OSError:
                    break

    def _serve_tcp(self) -> None:
        while not self._stop.is_set():
            r, _, _ = select.select([self.sock], [], [], 0.1)
            if not r:
                continue
            conn, peer = self.sock.accept()
            log.info("client connected from %s:%s", *peer[:2])
            conn.setblocking(False)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            core = self.core_factory()
            try:
                while not self._stop.is_set():
                    r, _, _ = select.select([conn], [], [], self.tick)
                    now = self.clock.now()
                    if r:
                        data = conn.recv(65536)
                        if not data:
                            break
                        core.feed(data, now)
                    for packet in core.poll(now):
                        conn.sendall(packet)
            except (ConnectionError, OSError) as exc:
                log.info("client %s:%s went away (%s)", peer[0], peer[1], exc)
            finally:
                conn.close()
                log.info("client disconnected")

    def _serve_tcp_shared(self) -> None:
        """One core, any number of TCP clients at once; a client that hangs up leaves the core as it was."""
        core = self.core = self.core_factory()
        addressed = hasattr(core, "feed_from") and hasattr(core, "poll_to")
        clients: dict[socket.socket, tuple] = {}

        def drop(conn: socket.socket, why: str) -> None:
            peer = clients.pop(conn, None)
            conn.close()
            if peer is not None:
                log.info("client %s:%s disconnected (%s)", peer[0], peer[1], why)
                forget = getattr(core, "forget", None)
                if callable(forget):
                    forget(peer)

        try:
            while not self._stop.is_set():
                r, _, _ = select.select([self.sock, *clients], [], [], self.tick)
                now = self.clock.now()
                for s in r:
                    if s is self.sock:
                        conn, peer = self.sock.accept()
                        conn.setblocking(False)
                        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                        clients[conn] = peer
                        log.info("client connected from %s:%s (%d connected)", peer[0], peer[1], len(clients))
                        continue
                    try:
                        data = s.recv(65536)
                    except (BlockingIOError, InterruptedError):
                        continue
                    except OSError as exc:
                        drop(s, str(exc))
                        continue
                    if not data:
                        drop(s, "hung up")
                        continue
                    if addressed:
                        core.feed_from(data, now, clients[s])
                    else:
                        core.feed(data, now)
                packets = core.poll_to(now) if addressed else [(p, None) for p in core.poll(now)]
                by_peer = {peer: conn for conn, peer in clients.items()}
                for packet, peer in packets:
                    targets = list(clients) if peer is None else [by_peer[peer]] if peer in by_peer else []
                    for conn in targets:
                        try:
                            conn.sendall(packet)
                        except OSError as exc:
                            drop(conn, str(exc))
        finally:
            for conn in list(clients):
                drop(conn, "server stopped")

    def _serve_udp(self) -> None:
        """Datagrams in, datagrams out. A core that tracks its clients (VISCA over IP answers each
        request at its own source address) provides `feed_from(data, now, peer)` and
        `poll_to(now) -> [(packet, peer)]`; any other core's replies go to the last sender."""
        core = self.core_factory()
        addressed = hasattr(core, "feed_from") and hasattr(core, "poll_to")
        last_peer = None
        self.sock.setblocking(False)
        while not self._stop.is_set():
            r, _, _ = select.select([self.sock], [], [], self.tick)
            now = self.clock.now()
            while r:
                try:
                    data, peer = self.sock.recvfrom(65536)
                except BlockingIOError:
                    break
                except OSError:  # ICMP unreachable from a client that went away
                    continue
                if addressed:
                    core.feed_from(data, now, peer)
                else:
                    core.feed(data, now)
                    last_peer = peer
            packets = core.poll_to(now) if addressed else [(pk, last_peer) for pk in core.poll(now)]
            for packet, peer in packets:
                if peer is None:
                    continue
                try:
                    self.sock.sendto(packet, peer)
                except OSError as exc:
                    log.debug("fake on udp: reply to %s failed (%s)", peer, exc)


