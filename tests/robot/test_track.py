"""`robot track`: frames from folders and videos to the CSV contract, --init, --annotate, clear errors."""

import argparse
import csv
import math

import cv2
import pytest

from bench.sequences import Ball, Scene
from core.errors import ConfigError
from robot import track, track_args

PERCEPTION = """\
tracker: kalman
target:
  colours:
    - {name: orange, space: lab, centre: [147, 169, 195], lower: [107, 11, 19], upper: [108, 11, 20]}
attention: {persistence: 0.0}
distance: {type: size, size_m: 0.2, measure: area}
"""


def parse(*argv):
    p = argparse.ArgumentParser()
    track_args.add_arguments(p)
    p.add_argument("--set", dest="overrides", action="append", default=[])
    return p.parse_args(list(argv))


def scene():
    return Scene(320, 240, balls=[Ball(-0.5, 0.0, 2.0, vx=0.3)])


def write_folder(tmp_path, n=12, sc=None):
    sc = sc or scene()
    d = tmp_path / "frames"
    d.mkdir()
    truths = []
    for i in range(n):
        img, truth, _ = sc.frame(i)
        cv2.imwrite(str(d / f"img{i}.png"), img)  # img10 must sort after img9
        truths.append(truth)
    return d, truths


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


def test_folder_to_csv_with_a_configured_colour(tmp_path):
    folder, truths = write_folder(tmp_path)
    (tmp_path / "p.yaml").write_text(PERCEPTION)
    out = tmp_path / "out.csv"
    assert track.run(parse(str(folder), "--out", str(out), "--perception", str(tmp_path / "p.yaml"))) == 0
    rows = read_csv(out)
    assert rows[0] == ["frame", "id", "x", "y", "w", "h", "distance", "confidence", "followed"]
    body = rows[1:]
    assert [int(r[0]) for r in body] == list(range(12))  # one row per frame, in numeric order
    for r, truth in zip(body, truths):
        x, y, w, h = (int(v) for v in r[2:6])
        u, v = truth[0].centre
        assert abs(x + (w - 1) / 2 - u) <= 1.5 and abs(y + (h - 1) / 2 - v) <= 1.5
        assert float(r[6]) == pytest.approx(truth[0].distance, rel=0.05)
        assert 0.0 <= float(r[7]) <= 1.0


def test_init_box_without_colours_learns_the_colour(tmp_path):
    folder, truths = write_folder(tmp_path)
    (u, v), rad = truths[0][0].centre, truths[0][0].radius
    box = f"{int(u - rad)},{int(v - rad)},{int(2 * rad)},{int(2 * rad)}"
    out = tmp_path / "out.csv"
    assert track.run(parse(str(folder), "--out", str(out), "--init", box)) == 0
    body = read_csv(out)[1:]
    assert len(body) == 12 and {r[1] for r in body} == {"1"}
    last = body[-1]
    x, w = int(last[2]), int(last[4])
    assert abs(x + (w - 1) / 2 - truths[-1][0].centre[0]) <= 2.0


def test_empty_frames_get_a_row_with_only_the_frame_number(tmp_path):
    folder, _ = write_folder(tmp_path, n=3, sc=Scene(320, 240, balls=[]))
    (tmp_path / "p.yaml").write_text(PERCEPTION)
    out = tmp_path / "out.csv"
    track.run(parse(str(folder), "--out", str(out), "--perception", str(tmp_path / "p.yaml")))
    assert read_csv(out)[1:] == [[str(i), "", "", "", "", "", "", "", ""] for i in range(3)]


def test_video_file_and_annotated_output(tmp_path):
    sc = scene()
    video = tmp_path / "in.mp4"
    vw = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (320, 240))
    assert vw.isOpened()
    for i in range(10):
        vw.write(sc.frame(i)[0])
    vw.release()
    (tmp_path / "p.yaml").write_text(PERCEPTION)
    out, ann = tmp_path / "out.csv", tmp_path / "ann.mp4"
    assert track.run(parse(str(video), "--out", str(out), "--perception", str(tmp_path / "p.yaml"),
                           "--annotate", str(ann))) == 0
    body = read_csv(out)[1:]
    assert len(body) == 10 and all(r[1] for r in body[1:])
    cap = cv2.VideoCapture(str(ann))
    count = 0
    while cap.read()[0]:
        count += 1
    assert count == 10


def test_overrides_reach_the_perception_section(tmp_path):
    (tmp_path / "p.yaml").write_text(PERCEPTION)
    cfg = track.load_perception(parse("x", "--perception", str(tmp_path / "p.yaml"), "--set", "perception.tracker=mosse"))
    assert cfg.tracker == "mosse"
    with pytest.raises(ConfigError, match="perception.tracker"):
        track.load_perception(parse("x", "--perception", str(tmp_path / "p.yaml"), "--set", "perception.tracker=kfc"))


def test_robot_config_perception_section_is_read(tmp_path):
    (tmp_path / "robot.yaml").write_text("name: bench\nperception:\n  type: tracking\n  tracker: predictive\n")
    assert track.load_perception(parse("x", "--config", str(tmp_path / "robot.yaml"))).tracker == "predictive"


@pytest.mark.parametrize("text", ["1,2,3", "a,b,c,d", "1,2,0,5"])
def test_bad_init_box_is_named(text):
    with pytest.raises(ConfigError, match="--init"):
        track.parse_box(text)


def test_missing_source_and_no_colour_are_clear(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        track.run(parse(str(tmp_path / "nope.mp4"), "--out", str(tmp_path / "o.csv")))
    folder, _ = write_folder(tmp_path, n=2)
    with pytest.raises(ConfigError, match="--init"):
        track.run(parse(str(folder), "--out", str(tmp_path / "o.csv")))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match="no images"):
        track.run(parse(str(tmp_path / "empty"), "--out", str(tmp_path / "o.csv")))


from hypothesis import given, strategies as st  # noqa: E402

from vision.types import Rect  # noqa: E402


@given(st.integers(-5000, 5000), st.integers(-5000, 5000), st.integers(1, 5000), st.integers(1, 5000))
def test_parse_box_round_trips(x, y, w, h):
    assert track.parse_box(f"{x},{y},{w}, {h}") == Rect(x, y, w, h)


@given(st.text(max_size=30))
def test_parse_box_rejects_garbage_with_a_config_error_only(text):
    try:
        r = track.parse_box(text)
    except ConfigError as exc:
        assert "--init" in str(exc)
    else:
        assert r.w > 0 and r.h > 0


def test_followed_column_and_the_closing_line(tmp_path, capsys):
    # Two balls of the configured colour: exactly one row per frame is the followed one, and the run ends
    # with frames, ms per frame and frames lost.
    sc = Scene(320, 240, balls=[Ball(-0.5, 0.0, 2.0, vx=0.3), Ball(0.5, 0.0, 2.0)])
    folder, _ = write_folder(tmp_path, n=12, sc=sc)
    (tmp_path / "p.yaml").write_text(PERCEPTION)
    out = tmp_path / "out.csv"
    assert track.run(parse(str(folder), "--out", str(out), "--perception", str(tmp_path / "p.yaml"))) == 0
    body = read_csv(out)[1:]
    by_frame = {}
    for r in body:
        by_frame.setdefault(int(r[0]), []).append(r[8])
    assert all(sorted(v) == ["0", "1"] for v in by_frame.values())
    err = capsys.readouterr().err
    assert "robot track: 12 frames," in err and "ms per frame (median)" in err and "(p95)" in err
    assert "0 frames lost" in err


def test_a_frame_without_the_target_reports_it_lost_below_the_threshold(tmp_path, capsys):
    # --init on a ball that then vanishes: its row stays, predicted where it was, below perception.model.lost.
    sc = scene()
    d = tmp_path / "frames"
    d.mkdir()
    img0, truth, _ = sc.frame(0)
    for i in range(6):
        img = sc.frame(i)[0] if i < 3 else Scene(320, 240, balls=[]).frame(i)[0]
        cv2.imwrite(str(d / f"{i:03d}.png"), img)
    (u, v), r = truth[0].centre, truth[0].radius
    out = tmp_path / "out.csv"
    assert track.run(parse(str(d), "--out", str(out), "--init",
                           f"{int(u - r)},{int(v - r)},{int(2 * r)},{int(2 * r)}")) == 0
    body = read_csv(out)[1:]
    from vision.config import ModelConfig
    lost = ModelConfig().lost
    assert all(float(r[7]) >= lost for r in body[:3])
    assert all(r[8] == "1" and float(r[7]) < lost for r in body[4:])
    assert "frames lost" in capsys.readouterr().err
