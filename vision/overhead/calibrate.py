"""The camera image -> table (metres) homography (seed 003, section 3.2, "Calibration").

The controller projects a known board; the tracker finds it in its own view
and fits a homography, which absorbs any camera tilt, yaw and off-centre
placement (the seed's Figure 3.2) because the table is a plane. Two ways:
a chessboard (OpenCV's detector, sub-pixel corners; its 180-degree ordering
ambiguity is resolved by the colour of the first square, so the board must
have an odd number of squares along one side and an even number along the
other), or the table's four corners clicked by an operator.

Lens distortion is not modelled: a wide lens would want cv2.undistort first.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np


class CalibrationError(ValueError):
    """The board could not be found or the points do not define a homography."""


class Homography:
    """Image pixels <-> table metres (H maps image to table; its inverse is kept for the way back)."""

    def __init__(self, H: np.ndarray) -> None:
        self.H = np.asarray(H, dtype=np.float64)
        self.inverse = np.linalg.inv(self.H)

    def to_table(self, x: float, y: float) -> tuple[float, float]:
        H = self.H
        w = H[2, 0] * x + H[2, 1] * y + H[2, 2]
        return (float((H[0, 0] * x + H[0, 1] * y + H[0, 2]) / w), float((H[1, 0] * x + H[1, 1] * y + H[1, 2]) / w))

    def to_image(self, x: float, y: float) -> tuple[float, float]:
        G = self.inverse
        w = G[2, 0] * x + G[2, 1] * y + G[2, 2]
        return (float((G[0, 0] * x + G[0, 1] * y + G[0, 2]) / w), float((G[1, 0] * x + G[1, 1] * y + G[1, 2]) / w))

    def jacobian(self, x: float, y: float) -> np.ndarray:
        """d(table)/d(image) at an image point: 2x2, metres per pixel."""
        H = self.H
        w = H[2, 0] * x + H[2, 1] * y + H[2, 2]
        u = H[0, 0] * x + H[0, 1] * y + H[0, 2]
        v = H[1, 0] * x + H[1, 1] * y + H[1, 2]
        return np.array([[(H[0, 0] * w - u * H[2, 0]) / w ** 2, (H[0, 1] * w - u * H[2, 1]) / w ** 2],
                         [(H[1, 0] * w - v * H[2, 0]) / w ** 2, (H[1, 1] * w - v * H[2, 1]) / w ** 2]])

    def metres_per_pixel(self, x: float, y: float) -> float:
        """Local linear scale (square root of the Jacobian's determinant)."""
        return float(np.sqrt(abs(np.linalg.det(self.jacobian(x, y)))))


def from_points(image_pts: Sequence[Sequence[float]], table_pts: Sequence[Sequence[float]]) -> Homography:
    """Homography from four or more image/table point pairs (least squares for more than four)."""
    src = np.asarray(image_pts, dtype=np.float64).reshape(-1, 2)
    dst = np.asarray(table_pts, dtype=np.float64).reshape(-1, 2)
    if src.shape[0] < 4 or src.shape != dst.shape:
        raise CalibrationError(f"need at least four image/table point pairs, got {src.shape[0]} and {dst.shape[0]}")
    H, _ = cv2.findHomography(src, dst, 0)
    if H is None or not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-18:
        raise CalibrationError("the points do not define a homography (three or more on one line?)")
    return Homography(H)


def from_corners(corners: Sequence[Sequence[float]], table_width: float, table_depth: float) -> Homography:
    """Four clicked image points of the table's corners, in the order (0,0), (W,0), (W,D), (0,D)."""
    if len(corners) != 4:
        raise CalibrationError(f"need the table's four corners, got {len(corners)} points")
    table = [(0.0, 0.0), (table_width, 0.0), (table_width, table_depth), (0.0, table_depth)]
    return from_points(corners, table)


@dataclass(frozen=True)
class Board:
    """A projected chessboard: squares along x and y, square side and its first corner on the table (m).

    Square (0, 0) (at `origin`) is dark. Inner corners are (squares_x - 1) x (squares_y - 1).
    """

    squares_x: int = 10
    squares_y: int = 7
    square: float = 0.08
    origin: tuple[float, float] = (0.2, 0.17)

    def inner_corners(self) -> np.ndarray:
        """Table coordinates of the inner corners, row by row (x fastest)."""
        ox, oy = self.origin
        pts = [(ox + (i + 1) * self.square, oy + (j + 1) * self.square)
               for j in range(self.squares_y - 1) for i in range(self.squares_x - 1)]
        return np.array(pts, dtype=np.float64)


def from_chessboard(gray: np.ndarray, board: Board) -> Homography:
    """Find `board` in a grey image and fit the homography; CalibrationError names what failed."""
    if (board.squares_x + board.squares_y) % 2 == 0:
        raise CalibrationError("board: squares_x + squares_y must be odd, or the board looks the same turned round")
    pattern = (board.squares_x - 1, board.squares_y - 1)
    found, corners = cv2.findChessboardCornersSB(gray, pattern, flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        found, corners = cv2.findChessboardCorners(gray, pattern, flags=cv2.CALIB_CB_ADAPTIVE_THRESH)
        if not found:
            raise CalibrationError(f"no {pattern[0]}x{pattern[1]}-corner chessboard found in the calibration image")
        corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1),
                                   (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.01))
    nx, ny = pattern
    grid = corners.reshape(ny, nx, 2).astype(np.float64)
    table = board.inner_corners()
    # The detector's corner order may start at any corner of the grid. A real camera never
    # mirrors, and the table frame (x, y, z up) seen from above appears mirrored in the image
    # (whose y points down), so the right order has a negative Jacobian determinant; of the
    # two such orders (180 degrees apart) the right one shows square (1, 1) dark.
    for cand in (grid, grid[::-1, ::-1], grid[::-1], grid[:, ::-1]):
        img = cand.reshape(-1, 2)
        H = from_points(img, table)
        c = img.mean(axis=0)
        if np.linalg.det(H.jacobian(float(c[0]), float(c[1]))) < 0 and _first_square_dark(gray, img, pattern):
            return H
    raise CalibrationError("the chessboard was found but its orientation could not be told (is squares_x + squares_y odd?)")


def _first_square_dark(gray: np.ndarray, img: np.ndarray, pattern: tuple[int, int]) -> bool:
    nx = pattern[0]
    quad = np.array([img[0], img[1], img[nx + 1], img[nx]])
    c = quad.mean(axis=0)
    # Square (1,1) of the board lies between inner corners 0, 1, nx, nx+1; (1+1) is even, like (0,0): dark.
    # Compare with a neighbour square (2,1), between corners 1, 2, nx+1, nx+2, which is light.
    quad2 = np.array([img[1], img[2], img[nx + 2], img[nx + 1]])
    c2 = quad2.mean(axis=0)
    return _sample(gray, c) < _sample(gray, c2)


def _sample(gray: np.ndarray, c: np.ndarray) -> float:
    x, y = int(round(c[0])), int(round(c[1]))
    return float(gray[max(0, y - 1):y + 2, max(0, x - 1):x + 2].mean())
