"""`robot overhead --record` and `--view`: the MCAP file read back against the CSV, and the live page over HTTP."""

from __future__ import annotations

import json
import sys
import urllib.request
from collections import Counter

import pytest

from robot.cli import main
from robot.overhead import Outputs, SimSource, load_overhead_config, read_csv, run

WORLD = """duration: 0.5
cars:
  - {name: a, path: {type: still, x: 0.3, y: 0.4, heading: 0.5}}
  - {name: b, colour: [30, 30, 32], path: {type: loop, centre: [0.8, 0.45], radii: [0.15, 0.1], speed: 0.2}}
"""


@pytest.fixture
def world(tmp_path):
    w = tmp_path / "w.yaml"
    w.write_text(WORLD)
    return w


def _messages(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        out = [(ch.topic, sc.name, msg.log_time, msg.data) for sc, ch, msg in reader.iter_messages()]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    return out, meta


def test_record_has_every_frame_and_the_csv_positions(tmp_path, world):
    pytest.importorskip("mcap")
    pytest.importorskip("foxglove_schemas_protobuf")
    out, rec = tmp_path / "o.csv", tmp_path / "run.mcap"
    assert main(["overhead", "configs/overhead/table.yaml", "--sim", str(world), "--csv", str(out),
                 "--record", str(rec)]) == 0
    rows = read_csv(out)
    times = sorted({r.t for r in rows})
    msgs, meta = _messages(rec)
    counts = Counter(t for t, *_ in msgs)
    assert len(times) == 15
    for topic in ("/camera/image", "/camera/annotations", "/cars", "/cars/poses"):
        assert counts[topic] == len(times), topic
    assert counts["/calibration"] == 1
    assert "tracker" in meta["config"]["yaml"] and meta["recording"]["frames"] == str(len(times))
    schemas = {t: s for t, s, *_ in msgs}
    assert schemas["/camera/image"] == "foxglove.CompressedImage" and schemas["/cars/poses"] == "foxglove.FrameTransforms"
    cal = json.loads(next(d for t, _, _, d in msgs if t == "/calibration"))
    assert len(cal["homography"]) == 3 and cal["table"] == {"width": 1.2, "depth": 0.9}
    recorded = {}
    for topic, _, log_time, data in msgs:
        if topic == "/cars":
            body = json.loads(data)
            assert log_time == round(body["t"] * 1e9)  # stamped with the frame's time
            for c in body["cars"]:
                recorded[(c["name"], round(c["t"], 4))] = c
    assert len(recorded) == len(rows)
    for r in rows:
        c = recorded[(r.name, round(r.t, 4))]
        assert c["x"] == pytest.approx(r.x, abs=1e-5) and c["y"] == pytest.approx(r.y, abs=1e-5)
        assert c["seen"] == r.seen
    from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
    img = CompressedImage()
    img.ParseFromString(next(d for t, _, _, d in msgs if t == "/camera/image"))
    assert img.format == "jpeg" and img.data[:2] == b"\xff\xd8"


def test_record_path_checked_before_the_run(tmp_path, world, capsys):
    out = tmp_path / "o.csv"
    code = main(["overhead", "--sim", str(world), "--csv", str(out), "--record", str(tmp_path / "no" / "r.mcap")])
    assert code == 2
    assert "--record" in capsys.readouterr().err and not out.exists()


def test_missing_extras_are_named(tmp_path, world, capsys, monkeypatch):
    monkeypatch.delitem(sys.modules, "robot.overhead_record", raising=False)
    monkeypatch.setitem(sys.modules, "mcap", None)
    monkeypatch.setitem(sys.modules, "mcap.writer", None)  # as if mcap were not installed
    assert main(["overhead", "--sim", str(world), "--record", str(tmp_path / "r.mcap")]) == 2
    assert "needs the `record` extra" in capsys.readouterr().err
    monkeypatch.setitem(sys.modules, "aiohttp", None)
    assert main(["overhead", "--sim", str(world), "--view", "0"]) == 2
    assert "needs the `view` extra" in capsys.readouterr().err


def _get(url: str) -> bytes:
    with urllib.request.urlopen(url, timeout=5) as r:
        return r.read()


def test_view_serves_the_cars_while_tracking(world):
    pytest.importorskip("aiohttp")
    from robot.view.overhead_page import open_overhead_view

    cfg = load_overhead_config("configs/overhead/table.yaml")
    view = open_overhead_view("127.0.0.1:0", (cfg.car.length, cfg.car.width), out=sys.stderr)
    fetched: dict = {}

    def fetch_midway(t, frame, reps, tracker):  # the page asked while the tracker is running
        if view.frames == 8 and not fetched:
            base = view.url.rstrip("/")
            fetched["page"] = _get(view.url).decode()
            fetched["state"] = json.loads(_get(base + "/api/state"))
            fetched["jpeg"] = _get(base + "/frame.jpg")
            fetched["reps"] = [r.as_dict() for r in reps]

    try:
        run(cfg, SimSource(str(world)), Outputs(None, None), ["a", "b"], observers=[view, fetch_midway])
    finally:
        view.close()
    assert "api/state" in fetched["page"] and "frame.jpg" in fetched["page"]
    st = fetched["state"]
    assert st["frames"] == 8 and [c["name"] for c in st["cars"]] == ["a", "b"]
    assert st["cars"] == fetched["reps"] and all(c["seen"] for c in st["cars"])
    assert fetched["jpeg"][:2] == b"\xff\xd8"


def test_view_from_the_command_line(world, capsys):
    pytest.importorskip("aiohttp")
    assert main(["overhead", "--sim", str(world), "--view", "0"]) == 0
    assert "overhead page: http://127.0.0.1:" in capsys.readouterr().err


def test_drawn_outline_covers_the_car(world):
    import numpy as np

    from robot.view.overhead_page import draw_cars
    from vision.overhead.calibrate import Homography
    from fakes.overhead.testbed import Testbed
    from fakes.overhead.world_file import load_world
    from vision.overhead.report import CarReport

    tb = Testbed(load_world(world))
    frame = tb.render(0.0, 0)
    hom = Homography(np.linalg.inv(tb.H))  # the testbed's own camera model, inverted
    img = draw_cars(frame, [CarReport("a", 0.0, 0.3, 0.4, 0.5, 0.0, 0.0, True)], hom, (0.04, 0.022))
    u, v = hom.to_image(0.3 + 0.02 * np.cos(0.5), 0.4 + 0.02 * np.sin(0.5))  # the middle of the front edge
    changed = np.any(img != frame, axis=2)
    assert changed[int(round(v)) - 2:int(round(v)) + 3, int(round(u)) - 2:int(round(u)) + 3].any()
    unseen = draw_cars(frame, [CarReport.unseen("a", 0.0)], hom, (0.04, 0.022))
    assert np.array_equal(unseen, frame)
