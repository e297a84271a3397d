import csv
import math

import cv2
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.errors import ConfigError
from fakes.overhead.testbed import Testbed as Bed
from fakes.overhead.world_file import load_world
from robot.cli import main
from robot.overhead import Outputs, read_csv
from vision.overhead.report import COLUMNS, CarReport

WORLD = """duration: 1.0
cars:
  - {name: a, path: {type: still, x: 0.3, y: 0.4, heading: 0.5}}
  - {name: b, colour: [30, 30, 32], path: {type: loop, centre: [0.8, 0.45], radii: [0.15, 0.1], speed: 0.2}}
"""


def test_sim_run_writes_the_contract_columns_and_tracks(tmp_path, capsys):
    w = tmp_path / "w.yaml"
    w.write_text(WORLD)
    out, truth = tmp_path / "o.csv", tmp_path / "t.csv"
    assert main(["overhead", "configs/overhead/table.yaml", "--sim", str(w), "--csv", str(out), "--truth", str(truth)]) == 0
    with open(out) as f:
        assert next(csv.reader(f)) == list(COLUMNS)
    reps, tru = read_csv(out), read_csv(truth)
    assert len(reps) == len(tru) == 2 * 30
    for r, t in zip(sorted(reps, key=lambda r: (r.t, r.name)), sorted(tru, key=lambda r: (r.t, r.name))):
        assert r.name == t.name and r.seen
        assert math.hypot(r.x - t.x, r.y - t.y) < 0.003


def test_folder_of_images_with_a_board_image_and_names(tmp_path):
    w = tmp_path / "w.yaml"
    w.write_text(WORLD)
    tb = Bed(load_world(w))
    frames = tmp_path / "frames"
    frames.mkdir()
    for i in range(5):
        cv2.imwrite(str(frames / f"f{i}.png"), tb.render(i / 30, i))
    cv2.imwrite(str(tmp_path / "board.png"), tb.render_board())
    out = tmp_path / "o.jsonl"
    code = main(["overhead", "configs/overhead/table.yaml", "--source", str(frames), "--names", "left,right",
                 "--set", f"calibration.image={tmp_path / 'board.png'}", "--jsonl", str(out)])
    assert code == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 10 and '"name": "left"' in lines[0]


def test_a_bad_key_is_named_by_its_path(tmp_path, capsys):
    w = tmp_path / "w.yaml"
    w.write_text(WORLD)
    assert main(["overhead", "configs/overhead/table.yaml", "--sim", str(w), "--set", "tracker.threshold=999"]) == 2
    assert "tracker.threshold" in capsys.readouterr().err
    assert main(["overhead", "configs/overhead/table.yaml", "--sim", str(w), "--set", "calibration.method=guess"]) == 2
    assert "calibration.method" in capsys.readouterr().err


def test_wrong_names_count_is_a_clear_error(tmp_path, capsys):
    w = tmp_path / "w.yaml"
    w.write_text(WORLD)
    assert main(["overhead", "configs/overhead/table.yaml", "--sim", str(w), "--names", "x,y,z"]) == 2
    assert "named 3 cars" in capsys.readouterr().err


num = st.one_of(st.just(math.nan), st.floats(-10, 10, allow_nan=False))


@settings(max_examples=50, deadline=None)
@given(st.lists(st.tuples(st.text("abcxyz_-0123456789", min_size=1, max_size=8), st.floats(0, 1e4),
                          num, num, num, num, num, st.booleans()), max_size=6))
def test_csv_round_trips(tmp_path_factory, rows):
    p = tmp_path_factory.mktemp("csv") / "o.csv"
    out = Outputs(str(p), None)
    reps = [CarReport(*r) for r in rows]
    out.write(reps)
    out.close()
    back = read_csv(p)
    assert len(back) == len(reps)
    for a, b in zip(reps, back):
        assert a.name == b.name and a.seen == b.seen and abs(a.t - b.t) < 1e-4
        for k in ("x", "y", "heading", "vx", "vy"):
            va, vb = getattr(a, k), getattr(b, k)
            assert (math.isnan(va) and math.isnan(vb)) or abs(va - vb) < 1e-5


@settings(max_examples=80, deadline=None)
@given(st.text(max_size=60))
def test_csv_reader_rejects_garbage_with_the_line(tmp_path_factory, line):
    p = tmp_path_factory.mktemp("csv") / "bad.csv"
    p.write_text(",".join(COLUMNS) + "\n" + line.replace("\r", "") + "\n")
    try:
        read_csv(p)
    except ConfigError as exc:
        assert "line 2" in str(exc)
