"""`robot run --record`: an MCAP file in Foxglove's schemas that opens indexed, and still opens when cut short."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("mcap", reason="the `record` extra (mcap) is not installed")

from mcap.reader import make_reader  # noqa: E402

from behaviours.types import Command  # noqa: E402
from core.types import BaseState, Frame, Intrinsics  # noqa: E402
from robot.cli import main  # noqa: E402
from robot.loop import TickRecord  # noqa: E402
from robot.mcap_read import decode_image, read_recording  # noqa: E402
from robot.record import Recorder  # noqa: E402


def test_a_recorded_run_opens_indexed_with_foxglove_schemas(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    assert main(["run", "--duration", "2", "--no-status", "--record", str(out)]) == 0
    with open(out, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        counts = {summary.channels[cid].topic: n for cid, n in summary.statistics.channel_message_counts.items()}
    assert topics["/camera/image"] == "foxglove.CompressedImage"
    assert topics["/camera/annotations"] == "foxglove.ImageAnnotations"
    assert topics["/base/odom"] == "foxglove.FrameTransform"
    assert topics["/log"] == "foxglove.Log"
    ticks = counts["/state"]
    assert ticks == 40  # 2 s at the sim config's 20 Hz
    for t in ("/command", "/base/state", "/pantilt", "/percept", "/base/odom", "/truth"):
        assert counts[t] == ticks, t
    assert counts["/camera/image"] > 0 and counts["/state/change"] >= 1 and counts["/log"] >= 1
    rec = read_recording(out)
    assert not rec.truncated and rec.metadata["recording"]["dropped"] == "0"
    assert "behaviour:" in rec.metadata["config"]["yaml"]
    img = decode_image(rec.topic("/camera/image")[0].data)
    assert img.shape == (240, 320, 3)
    boxes = [m.data for m in rec.topic("/camera/annotations") if m.data.points]
    assert boxes and len(boxes[-1].points[0].points) == 4
    truth = rec.topic("/truth")[-1].data
    assert truth["targets"][0]["name"] and "body" in truth
    changes = [m.data for m in rec.topic("/state/change")]
    assert changes[0]["from"] == "search" and changes[0]["reason"]


@pytest.mark.slow  # robot run of the whole robot in a subprocess
def test_a_recording_killed_mid_run_reads_up_to_its_last_chunk(tmp_path: Path) -> None:
    out = tmp_path / "killed.mcap"
    exe = Path(sys.executable).with_name("robot")
    proc = subprocess.Popen([str(exe), "run", "--realtime", "--duration", "60", "--no-status", "--record", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and (not out.exists() or out.stat().st_size < 1_500_000):
            time.sleep(0.1)  # waiting on a subprocess, not timing the robot
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert out.stat().st_size >= 1_500_000, "the recording never grew past its first chunk"
    with open(out, "rb") as f, pytest.raises(Exception):
        make_reader(f).get_summary()  # no footer: the indexed reader cannot open it ...
    rec = read_recording(out)  # ... the streaming one reads every complete chunk
    assert rec.truncated
    ticks = sorted(rec.by_tick("/state"))
    assert len(ticks) >= 10 and ticks == list(range(len(ticks)))
    assert rec.topic("/camera/image") and "config" in rec.metadata


def _record(i: int) -> TickRecord:
    img = __import__("numpy").zeros((24, 32, 3), "uint8")
    frame = Frame(img, i * 0.05, i, Intrinsics.from_fov(32, 24, 1.0))
    return TickRecord(i * 0.05, "search", None, BaseState(i * 0.05), Command(0.1, 0.2), 0.001, False, frame)


def test_a_stalled_writer_drops_ticks_and_never_blocks_the_loop(tmp_path: Path) -> None:
    rec = Recorder(tmp_path / "slow.mcap", queue_ticks=2)
    gate = threading.Event()
    real = rec._write_tick

    def stalled(*a):  # a disk that hangs
        gate.wait(30)
        real(*a)

    rec._write_tick = stalled
    done = threading.Event()

    def ticks() -> None:
        for i in range(20):
            rec(_record(i))
        done.set()

    threading.Thread(target=ticks, daemon=True).start()
    assert done.wait(10), "the observer blocked the tick"
    assert rec.dropped >= 17
    gate.set()
    rec.close()
    got = read_recording(tmp_path / "slow.mcap")
    assert got.metadata["recording"]["dropped"] == str(rec.dropped)
    assert len(got.by_tick("/state")) == 20 - rec.dropped


def test_a_broken_file_never_raises_into_the_tick(tmp_path: Path) -> None:
    rec = Recorder(tmp_path / "broken.mcap")
    rec._q = None  # anything going wrong inside the observer
    for i in range(3):
        rec(_record(i))  # must not raise
    assert rec.errors == 3


def test_a_page_that_cannot_be_served_still_finishes_the_recording(tmp_path: Path, capsys) -> None:
    import socket

    busy = socket.socket()
    busy.bind(("127.0.0.1", 0))
    busy.listen()
    try:
        port = busy.getsockname()[1]
        out = tmp_path / "r.mcap"
        assert main(["run", "--duration", "1", "--no-status", "--record", str(out), "--view", f"127.0.0.1:{port}"]) == 2
    finally:
        busy.close()
    assert "--view 127.0.0.1:" in capsys.readouterr().err
    assert not read_recording(out).truncated  # closed with its footer
