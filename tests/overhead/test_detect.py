import math

import cv2
import numpy as np

from tests.overhead.conftest import still_world, true_homography
from vision.overhead.detect import CarSize, blobs, cut, detect, fill, fill_holes, refine, threshold

SIZE = CarSize(length=20.0, width=10.0)


def _rect_mask(shape, rects):
    m = np.zeros(shape, np.uint8)
    for x0, y0, x1, y1 in rects:
        m[y0:y1, x0:x1] = 255
    return m


def test_threshold_keeps_only_brighter_than_level():
    g = np.array([[109, 110, 111, 250]], np.uint8)
    assert threshold(g, 110).tolist() == [[0, 0, 255, 255]]


def test_a_car_with_a_windscreen_hole_is_one_blob_at_its_centre():
    m = _rect_mask((40, 60), [(20, 15, 40, 25)])
    m[17:23, 32:36] = 0  # the windscreen, darker than the threshold
    found = blobs(fill(m, 0, 5), SIZE)
    assert len(found) == 1
    assert abs(found[0].cx - 29.5) < 0.01 and abs(found[0].cy - 19.5) < 0.01


def test_fill_holes_fills_enclosed_only():
    m = _rect_mask((20, 20), [(2, 2, 12, 12)])
    m[5:8, 5:8] = 0        # enclosed
    m[0:3, 15:18] = 0       # background
    out = fill_holes(m)
    assert out[6, 6] == 255 and out[1, 16] == 0


def test_closing_does_not_glue_a_blob_to_the_window_edge():
    # Regression: OpenCV's default erosion border is foreground, which left a blob touching the
    # edge of a window wider after closing, moving its centroid.
    m = _rect_mask((30, 30), [(0, 10, 12, 20)])
    out = fill(m, 0, 7)
    assert int(out.sum() // 255) == 120


def test_noise_and_a_hand_are_not_cars():
    m = _rect_mask((200, 200), [(10, 10, 13, 13), (50, 50, 150, 150)])
    assert blobs(fill(m, 0, 5), SIZE) == []


def test_two_cars_nose_to_tail_are_cut_across_the_fitted_line():
    m = _rect_mask((40, 80), [(10, 15, 30, 25), (30, 15, 50, 25)])
    found = sorted(blobs(m, SIZE), key=lambda b: b.cx)
    assert len(found) == 2 and all(b.split for b in found)
    assert abs(found[0].cx - 19.5) < 0.6 and abs(found[1].cx - 39.5) < 0.6


def test_three_cars_in_a_row_are_cut_again_where_the_area_says():
    xs, ys = np.nonzero(_rect_mask((40, 100), [(10, 15, 70, 25)]).T)
    parts = cut(xs, ys, 3, SIZE)
    assert len(parts) == 3
    assert sorted(round(float(p[0].mean())) for p in parts) == [20, 40, 60]


def test_side_by_side_twins_split_between_the_predicted_centres():
    m = _rect_mask((40, 60), [(20, 10, 40, 20), (20, 20, 40, 30)])
    found = sorted(blobs(m, SIZE, centres=[(29.5, 14.5), (29.5, 24.5)]), key=lambda b: b.cy)
    assert [round(b.cy, 1) for b in found] == [14.5, 24.5]


def test_rendered_cars_are_found_within_a_millimetre(tilted):
    cars = [{"x": 0.3, "y": 0.3, "heading": 0.4}, {"x": 0.8, "y": 0.6, "heading": 2.0, "colour": [30, 30, 32]},
            {"x": 0.6, "y": 0.2, "heading": -1.0, "colour": [40, 180, 60]}]
    tb = still_world(cars, **tilted)
    hom = true_homography(tb)
    mpp = hom.metres_per_pixel(320, 240)
    gray = cv2.cvtColor(tb.render(0.0, 0), cv2.COLOR_BGR2GRAY)
    found = detect(gray, 110, CarSize(0.04 / mpp, 0.022 / mpp), close=7)
    assert len(found) == 3
    for c in cars:
        best = min(math.dist(hom.to_table(*refine(gray, b, 110)), (c["x"], c["y"])) for b in found)
        assert best < 0.001
