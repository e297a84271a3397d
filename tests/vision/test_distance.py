"""Distance models: pinhole from size, the area table (seed 002, Table I) with leave-one-out error, depth median."""

from __future__ import annotations

import math
import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from core.errors import ConfigError
from core.schema import load
from core.types import Intrinsics
from vision.circles import find_circles
from vision.distance import (SEED002_TABLE1_AREAS, SEED002_TABLE1_DISTANCES, DepthDistanceConfig, DistanceConfig,
                             DistanceEstimator,
                             SizeDistanceConfig, TableDistanceConfig, distance_from_depth, distance_from_size,
                             fit_area_distance, leave_one_out, parse_area_distance_csv)
from vision.types import Detection, Rect

TABLE_CSV = Path(__file__).parent / "data" / "seed002_table1_area_distance.csv"
DOC = Path(__file__).parents[2] / "docs" / "readme" / "vision-detection.md"
CAM = Intrinsics.from_fov(640, 480, math.radians(60))


def test_pinhole_range_of_seed001s_circle_rendered_at_known_distances():
    for z in (0.5, 1.0, 2.0, 3.0):
        d_px = CAM.fx * 0.165 / z
        yy, xx = np.mgrid[0:480, 0:640]
        # the pixels whose centres a disc of diameter d_px covers (cv2.circle draws ~0.5 px fatter)
        m = np.where((xx - 320.3) ** 2 + (yy - 240.6) ** 2 <= (d_px / 2) ** 2, 255, 0).astype(np.uint8)
        (c,) = find_circles(m)
        est = DistanceEstimator(SizeDistanceConfig(size_m=0.165)).estimate(c, CAM)
        assert est == pytest.approx(z, rel=0.04)
        by_area = DistanceEstimator(SizeDistanceConfig(size_m=0.165, measure="area")).estimate(c, CAM)
        assert by_area == pytest.approx(z, rel=0.01)
    assert distance_from_size(0, 0.165, 500) is None


def test_table_constants_match_the_seed_csv():
    areas, dists = parse_area_distance_csv(TABLE_CSV.read_text(), str(TABLE_CSV))
    assert areas == SEED002_TABLE1_AREAS and dists == SEED002_TABLE1_DISTANCES


def test_power_fit_recovers_an_exact_power_law():
    areas = [100.0, 400.0, 1600.0, 6400.0, 25600.0]
    dists = [50.0 * a ** -0.5 for a in areas]
    m = fit_area_distance(areas, dists)
    assert (m.p, m.q) == pytest.approx((50.0, -0.5))
    assert leave_one_out(areas, dists).max_abs < 1e-9
    assert m.area_at(m.predict(1234.0)) == pytest.approx(1234.0)
    log = fit_area_distance(areas, [20 - 1.5 * math.log(a) for a in areas], "log")
    assert (log.p, log.q) == pytest.approx((20.0, -1.5))
    assert log.predict(1e9) is None  # past where the log model reaches 0 m


def _doc_number(label: str) -> float:
    text = DOC.read_text()
    m = re.search(re.escape(label) + r"[^0-9]*([0-9]+\.[0-9]+) m", text)
    assert m, f"{DOC} should state the {label}"
    return float(m.group(1))


def test_leave_one_out_error_on_table_one_is_what_the_readme_says():
    areas, dists = parse_area_distance_csv(TABLE_CSV.read_text())
    power, log = leave_one_out(areas, dists, "power"), leave_one_out(areas, dists, "log")
    assert len(power.errors) == 10
    assert _doc_number("power model leave-one-out mean absolute error") == pytest.approx(power.mean_abs, abs=0.005)
    assert _doc_number("power model leave-one-out RMS error") == pytest.approx(power.rms, abs=0.005)
    assert _doc_number("log model leave-one-out mean absolute error") == pytest.approx(log.mean_abs, abs=0.005)
    assert _doc_number("log model leave-one-out RMS error") == pytest.approx(log.rms, abs=0.005)
    # Both models range farther for smaller blobs across the table (a follower needs monotonic distance).
    for kind in ("power", "log"):
        m = fit_area_distance(areas, dists, kind)
        grid = np.geomspace(min(areas), max(areas), 50)
        z = [m.predict(a) for a in grid]
        assert all(b < a for a, b in zip(z, z[1:]))


def test_table_estimator_scales_area_to_the_reference_width():
    model = DistanceEstimator(TableDistanceConfig(reference_width=320))
    det = Detection(Rect(0, 0, 100, 100), (50, 50), area=4 * 12365.0)  # 640 px camera: 4x the 320 px area
    assert model.estimate(det, CAM) == pytest.approx(DistanceEstimator(TableDistanceConfig()).model.predict(12365.0))


def test_distance_configs_load_as_a_tagged_union_and_bad_tables_are_named():
    from dataclasses import dataclass, field

    @dataclass
    class Holder:
        distance: DistanceConfig = field(default_factory=SizeDistanceConfig)

    assert isinstance(load(Holder, {"distance": {"type": "depth"}}).distance.inner, float)
    assert load(Holder, {"distance": {"type": "table", "model": "log"}}).distance.model == "log"
    with pytest.raises(ConfigError, match="3 areas but 2 distances"):
        load(Holder, {"distance": {"type": "table", "areas": [1, 2, 3], "distances": [1, 2]}})
    with pytest.raises(ConfigError, match=r"distances\[1\] = -2.0"):
        load(Holder, {"distance": {"type": "table", "areas": [1, 2], "distances": [1, -2]}})
    with pytest.raises(ConfigError, match="size_m"):
        load(Holder, {"distance": {"type": "size", "size_m": 0}})


@settings(max_examples=60, deadline=None)
@given(rows=st.lists(st.tuples(st.floats(1, 1e6), st.floats(0.05, 100)), min_size=2, max_size=20,
                     unique_by=lambda r: r[0]))
def test_csv_round_trip(rows):
    text = "area_px2,distance_m\n" + "".join(f"{a!r},{d!r}\n" for a, d in rows)
    areas, dists = parse_area_distance_csv(text)
    assert areas == [a for a, _ in rows] and dists == [d for _, d in rows]


@settings(max_examples=60, deadline=None)
@given(junk=st.text(max_size=40))
def test_csv_garbage_gives_a_value_error_naming_the_source(junk):
    text = "area_px2,distance_m\n10,1\n" + junk
    try:
        parse_area_distance_csv(text, "table.csv")
    except ValueError as exc:
        assert str(exc).startswith("table.csv")


def test_csv_errors_name_the_line():
    with pytest.raises(ValueError, match="line 1: header"):
        parse_area_distance_csv("a,b\n1,2\n")
    with pytest.raises(ValueError, match="line 3: 'x,2' is not two numbers"):
        parse_area_distance_csv("area_px2,distance_m\n1,2\nx,2\n")
    with pytest.raises(ValueError, match="at least 2"):
        parse_area_distance_csv("area_px2,distance_m\n1,2\n")


def test_depth_median_ignores_holes_and_outliers():
    rng = np.random.default_rng(3)
    depth = np.full((240, 320), 5.0, np.float32)  # background wall
    box = Rect(100, 80, 60, 60)
    depth[80:140, 100:160] = 1.5 + rng.normal(0, 0.01, (60, 60))
    holes = rng.random((240, 320)) < 0.3
    depth[holes] = 0.0
    depth[rng.random((240, 320)) < 0.1] = np.nan
    depth[100:104, 120:124] = 0.2  # a fleck of something close
    assert distance_from_depth(depth, box) == pytest.approx(1.5, abs=0.01)
    det = Detection(box, box.centre, 3600.0)
    assert DistanceEstimator(load(DepthDistanceConfig, {})).estimate(det, CAM, depth) == pytest.approx(1.5, abs=0.01)
    assert DistanceEstimator(load(DepthDistanceConfig, {})).estimate(det, CAM, None) is None
    empty = np.zeros_like(depth)
    assert distance_from_depth(empty, box) is None
    assert distance_from_depth(depth, Rect(400, 400, 10, 10)) is None



def test_depth_offset_ranges_the_centre_of_a_ball() -> None:
    import numpy as np
    from vision.distance import DepthDistanceConfig, DistanceEstimator
    from vision.types import Detection, Rect

    depth = np.full((120, 160), 1.4, np.float32)
    det = Detection(Rect(60, 40, 20, 20), (69.5, 49.5), 314.0)
    cam = type("Cam", (), {"width": 160, "height": 120, "fx": 140.0, "fy": 140.0, "cx": 79.5, "cy": 59.5})()
    assert DistanceEstimator(DepthDistanceConfig()).estimate(det, cam, depth) == pytest.approx(1.4)
    assert DistanceEstimator(DepthDistanceConfig(offset=0.1)).estimate(det, cam, depth) == pytest.approx(1.5)


@given(st.floats(5.0, 80.0), st.floats(0.05, 0.95), st.sampled_from(["bottom", "top", "left", "right"]))
def test_a_disc_cut_by_one_frame_edge_gives_its_whole_diameter(r, shown, edge):
    # The geometric box of a disc of radius r with `shown` of its diameter in a 320 x 240 frame, cut by `edge`.
    from vision.distance import cut_disc_diameter
    from vision.types import Rect

    W, H = 320, 240
    h = 2 * r * shown  # the segment's height
    chord = 2 * math.sqrt(max(0.0, r * r - (r - h) ** 2)) if h < r else 2 * r
    a, b = int(round(chord)), max(1, int(round(h)))
    box = {"bottom": Rect(100, H - b, a, b), "top": Rect(100, 0, a, b),
           "left": Rect(0, 10, b, a), "right": Rect(W - b, 10, b, a)}[edge]
    if a < 4 or b < 3:
        return
    got = cut_disc_diameter(box, W, H)
    # rounding the box to whole pixels: one pixel on the chord and the segment's height
    assert got == pytest.approx(2 * r, abs=1.5 + 2 * r / b)


def test_an_uncut_or_corner_box_is_not_a_cut_disc():
    from vision.distance import cut_disc_diameter
    from vision.types import Rect

    assert cut_disc_diameter(Rect(100, 100, 40, 40), 320, 240) is None
    assert cut_disc_diameter(Rect(0, 220, 30, 20), 320, 240) is None


def test_the_pipeline_ranges_a_ball_half_under_the_view_by_its_whole_size():
    # sim world 20 of --seed 1: a ball 0.36 m away, 9 px of it above the bottom edge, read 1.05 m away by its
    # larger side, so the follower drove on toward it.
    from core.types import Intrinsics
    from tests.vision.test_acquire import _red_ball_class
    from vision.config import PerceptionConfig, TargetConfig
    from vision.pipeline import Pipeline

    cam = Intrinsics.from_fov(320, 240, math.radians(60))
    cfg = PerceptionConfig(target=TargetConfig(colours=[_red_ball_class()], shape="round", min_area=12),
                           distance=SizeDistanceConfig(size_m=0.2, measure="diameter"))
    r_px = 60
    truth = math.sqrt((cam.fx * 0.1 / r_px) ** 2 + 0.1 ** 2)  # the sphere model's range for that image radius
    ranges = []
    for cy in (200, 230, 260, 280):  # the ball slides down out of the view
        img = np.full((240, 320, 3), 120, np.uint8)
        cv2.circle(img, (160, cy), r_px, (30, 30, 200), -1)
        pipe = Pipeline(cfg, cam)
        for i in range(6):
            p = pipe.process(img, i * 0.05)
        assert p.followed is not None, cy
        ranges.append(p.followed.distance)
    # (the off-axis correction, taken at the cut blob's centroid, reads it up to 17 % far; by its larger side 60 % far)
    assert all(abs(d - truth) < 0.2 * truth for d in ranges), (truth, ranges)


def test_a_target_ranged_by_its_width_keeps_its_range_as_the_frame_edge_cuts_it():
    # pwm world 2 of --seed 1: a shirt leaving the view by the side read 3-14 m away at 0.6 m.
    from core.types import Intrinsics
    from vision.colour import ColourClassConfig
    from vision.config import PerceptionConfig, TargetConfig
    from vision.pipeline import Pipeline

    shirt = ColourClassConfig(name="shirt", space="hsv", centre=[115.0, 210.0, 150.0], lower=[5.0, 70.0, 120.0],
                              upper=[5.0, 45.0, 105.0])  # configs/pwm.yaml's
    cam = Intrinsics.from_fov(320, 240, math.radians(50))
    cfg = PerceptionConfig(target=TargetConfig(colours=[shirt], min_area=150),
                           distance=SizeDistanceConfig(size_m=0.45, measure="width"))
    pipe = Pipeline(cfg, cam)
    w_px = 200
    truth = cam.fx * 0.45 / w_px
    ranges = []
    for i, x0 in enumerate([60] * 10 + list(range(66, 250, 6))):  # then slides out by the right edge
        img = np.full((240, 320, 3), 120, np.uint8)
        cv2.rectangle(img, (x0, 40), (x0 + w_px - 1, 200), (200, 60, 30), -1)
        p = pipe.process(img, i * 0.05)
        if p.followed is not None and not p.followed.predicted:
            ranges.append(p.followed.distance)
    assert len(ranges) >= 25
    assert all(d <= truth * 1.05 for d in ranges), (truth, [round(d, 2) for d in ranges])
