"""Seed 004's marker detector on drawn and rendered frames: identity, front/back, persistence, rejection."""

from __future__ import annotations

import math

import cv2
import numpy as np
from hypothesis import given, strategies as st

from vision.markers.detector import MarkerDetector
from vision.markers.model import DOWN, LEFT, RIGHT, UP, MarkerModel, model_patterns, step_code
from vision.markers.pose import Calibration, floor_pose
from vision.markers.strips import find_strips, shape_likelihood

R1 = MarkerModel("r1", (("R", "R"), ("B", "B")))
R2 = MarkerModel("r2", (("B", "R"), ("R", "R")))
BGR = {"R": (40, 40, 245), "B": (245, 90, 30)}


def draw_marker(img, m: MarkerModel, cx, cy, heading, length=24.0, width=4.0):
    """Draw a marker seen from above; heading is the image direction of its front (x right, y down)."""
    ux, uy = math.cos(heading), math.sin(heading)
    rx, ry = -uy, ux
    for (pu, pv), colour in zip(m.points, m.colours):
        sx, sy = cx + (pu * rx + pv * ux) * length, cy + (pu * ry + pv * uy) * length
        box = ((sx, sy), (length, width), math.degrees(heading))
        cv2.fillConvexPoly(img, np.round(cv2.boxPoints(box) * 16).astype(np.int32), BGR[colour], cv2.LINE_AA, 4)


def frame():
    return np.full((480, 640, 3), 120, np.uint8)


def run(det, imgs):
    out = []
    for k, img in enumerate(imgs):
        out = det.process(img, 0.1 * k)
    return out


def test_step_codes_follow_the_strip_axes():
    assert step_code(1.0, 0.0) == RIGHT and step_code(0.0, 1.0) == UP
    assert step_code(-1.0, 0.1) == LEFT and step_code(0.05, -2.0) == DOWN
    assert step_code(1.0, 1.0) is None  # diagonal: no code


def test_model_patterns_have_no_diagonal_steps_and_cover_all_full_sequences():
    table = model_patterns([R1])
    fours = [k for k in table if len(k[1]) == 4]
    # 4 strips on a rectangle: a path through all four with only straight steps goes round it: 8 of 24 orders
    assert sum(len(table[k]) for k in fours) == 8


@given(st.floats(-1.4, 1.4), st.floats(0.5, 3.0))
def test_chain_code_of_a_rotated_marker_is_unchanged_below_90_degrees(rot, scale):
    """The codes are taken in the blobs' own axes, so turning the whole marker by under 90 degrees keeps them."""
    c, s = math.cos(rot), math.sin(rot)
    base = [(0.0, 0.0), (0.8, 0.0), (0.8, -2.0)]
    pts = [(scale * (c * u - s * v), scale * (s * u + c * v)) for u, v in base]
    ax, ay = -s, c  # the rotated "up"
    rx, ry = c, s
    codes = []
    for (x0, y0), (x1, y1) in zip(pts, pts[1:]):
        dx, dy = x1 - x0, y1 - y0
        codes.append(step_code(dx * rx + dy * ry, dx * ax + dy * ay))
    assert codes == [RIGHT, DOWN]


@given(st.floats(0.5, 100), st.floats(0.5, 100))
def test_shape_likelihood_is_a_probability_and_peaks_at_the_strip_aspect(length, width):
    lik = shape_likelihood(length, width, 6.0)
    assert 0.0 <= lik <= 1.0
    assert lik <= shape_likelihood(6.0, 1.0, 6.0)


def test_round_and_square_blobs_are_not_eligible():
    img = frame()
    cv2.circle(img, (100, 100), 10, BGR["R"], -1)
    cv2.rectangle(img, (300, 300), (320, 320), BGR["B"], -1)
    blobs = find_strips(img)
    assert len(blobs) == 2 and all(b.shape_likelihood == 0.0 for b in blobs)


def test_two_robots_told_apart_by_colours_and_front_found_at_any_heading():
    for heading in (0.0, 1.0, 2.5, -2.0, math.pi):
        img = frame()
        draw_marker(img, R1, 200, 240, heading)
        draw_marker(img, R2, 450, 240, heading + 1.0)
        det = MarkerDetector([R1, R2], 640, 480, persistence=3)
        seen = {s.robot: s for s in run(det, [img] * 4)}
        assert set(seen) == {"r1", "r2"}, heading
        assert math.hypot(seen["r1"].u - 200, seen["r1"].v - 240) < 3
        assert math.hypot(seen["r2"].u - 450, seen["r2"].v - 240) < 3
        for name, h in (("r1", heading), ("r2", heading + 1.0)):
            assert seen[name].front_known
            assert math.cos(seen[name].heading - h) > 0.95, (name, heading, seen[name].heading)


def test_persistence_interval_holds_back_a_new_pattern_until_it_has_lasted():
    img = frame()
    draw_marker(img, R1, 300, 240, 0.3)
    det = MarkerDetector([R1], 640, 480, persistence=10)
    assert run(det, [img] * 9) == []
    assert [s.robot for s in det.process(img, 1.0)] == ["r1"]
    flash = MarkerDetector([R1], 640, 480, persistence=0)
    assert [s.robot for s in run(flash, [img])] == ["r1"]


def test_a_partly_hidden_marker_keeps_its_blob_group_and_its_centre():
    full = frame()
    draw_marker(full, R1, 300, 240, 0.0)
    half = full.copy()
    cv2.rectangle(half, (300, 200), (340, 280), (120, 120, 120), -1)  # hides the front row (heading 0: +x)
    det = MarkerDetector([R1], 640, 480, persistence=3)
    first = run(det, [full] * 4)[0]
    later = det.process(half, 0.5)
    assert len(later) == 1 and later[0].blobs == 2 and later[0].blob_ids < first.blob_ids
    assert math.hypot(later[0].u - 300, later[0].v - 240) < 4
    again = det.process(full, 0.6)
    assert again[0].blobs == 4  # grows back when the lost strips return


def test_floor_pose_of_a_camera_looking_straight_down():
    # Camera 4 m above (2, 3), image top facing +y (north): x_cam east, y_cam south, z_cam down.
    R = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))
    C = np.array([2.0, 3.0, 4.0])
    t = tuple(-(np.asarray(R) @ C))
    cal = Calibration(300.0, 300.0, 320.0, 240.0, R, t)
    x, y, th = floor_pose(cal, 320.0 + 75.0, 240.0, -math.pi / 2, 0.0)  # 75 px right, heading image-up
    assert abs(x - 3.0) < 1e-9 and abs(y - 3.0) < 1e-9 and abs(th - math.pi / 2) < 1e-6
