import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.overhead.conftest import still_world
from vision.overhead.calibrate import Board, CalibrationError, Homography, from_chessboard, from_corners, from_points


def _board_of(tb):
    b = tb.world.board
    return Board(b.squares_x, b.squares_y, b.square, tuple(b.origin))


@pytest.mark.parametrize("camera", [
    {},
    {"tilt": 5.0, "roll": -4.0, "yaw": 12.0, "offset": [0.06, -0.04]},
    {"yaw": 180.0, "offset": [-0.04, 0.02], "tilt": -3.0},
])
def test_projected_chessboard_gives_the_table_within_two_millimetres(camera):
    tb = still_world([], camera=camera)
    hom = from_chessboard(cv2.cvtColor(tb.render_board(), cv2.COLOR_BGR2GRAY), _board_of(tb))
    truth = np.linalg.inv(tb.H)
    for u, v in [(60, 60), (320, 240), (600, 420), (100, 400)]:
        p = truth @ np.array([u, v, 1.0])
        assert math.dist(hom.to_table(u, v), p[:2] / p[2]) < 0.002


def test_no_board_in_view_is_a_calibration_error():
    tb = still_world([{"x": 0.5, "y": 0.5}])
    with pytest.raises(CalibrationError, match="no 9x6-corner chessboard"):
        from_chessboard(cv2.cvtColor(tb.render(0.0, 0), cv2.COLOR_BGR2GRAY), Board())


def test_a_symmetric_board_is_refused():
    with pytest.raises(CalibrationError, match="odd"):
        from_chessboard(np.zeros((48, 64), np.uint8), Board(squares_x=8, squares_y=6))


def test_four_clicked_corners():
    tb = still_world([])
    corners = []
    for x, y in [(0, 0), (1.2, 0), (1.2, 0.9), (0, 0.9)]:
        p = tb.H @ np.array([x, y, 1.0])
        corners.append(p[:2] / p[2])
    hom = from_corners(corners, 1.2, 0.9)
    p = tb.H @ np.array([0.7, 0.2, 1.0])
    assert hom.to_table(*(p[:2] / p[2])) == pytest.approx((0.7, 0.2), abs=1e-6)
    with pytest.raises(CalibrationError, match="four corners"):
        from_corners(corners[:3], 1.2, 0.9)


def test_collinear_points_are_refused():
    with pytest.raises(CalibrationError):
        from_points([(0, 0), (1, 1), (2, 2), (3, 3)], [(0, 0), (1, 0), (1, 1), (0, 1)])


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.0015, 0.004), st.floats(-3.0, 3.0),
       st.floats(0.0, 640.0), st.floats(0.0, 480.0))
def test_homography_round_trips_and_its_jacobian_matches(px, py, scale, angle, u, v):
    c, s = math.cos(angle), math.sin(angle)
    H = np.array([[scale * c, -scale * s, px], [scale * s, scale * c, py], [1e-5 * px, 2e-5 * py, 1.0]])
    hom = Homography(H)
    x, y = hom.to_table(u, v)
    assert hom.to_image(x, y) == pytest.approx((u, v), abs=1e-6)
    e = 1e-3
    num = np.array([np.subtract(hom.to_table(u + e, v), hom.to_table(u - e, v)),
                    np.subtract(hom.to_table(u, v + e), hom.to_table(u, v - e))]).T / (2 * e)
    assert np.allclose(hom.jacobian(u, v), num, atol=1e-9)
