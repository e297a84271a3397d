"""`robot network --view`: the learnt graph and routes as text and as a picture over the floor plan."""

from __future__ import annotations

import cv2

from network.view import draw_view, graph_text

SUMMARY = {
    "cameras": ["A", "B", "C"], "live": ["A", "C"], "floor": [10.0, 5.0], "blocks": [[3, 2, 6, 3]],
    "positions": {"A": [1, 1], "B": [5, 1], "C": [9, 4]},
    "reports": {"A": {"neighbours": ["C"]}, "C": {"neighbours": ["A"]}},
    "routes": [{"t": 3.0, "robot": "r1", "path": ["A", "C"]}],
}


def test_text_names_each_camera_its_neighbours_and_the_routes():
    text = graph_text(SUMMARY)
    assert text.splitlines() == ["A: neighbours C", "B: dead or silent", "C: neighbours A", "route t=3.0 r1: A-C"]


def test_picture_draws_links_routes_and_dead_cameras(tmp_path):
    out = tmp_path / "g.png"
    draw_view(SUMMARY, str(out))
    img = cv2.imread(str(out))
    assert img.shape == (5 * 50 + 40, 10 * 50 + 40, 3)
    red_route = (img[:, :, 2] > 180) & (img[:, :, 0] < 80) & (img[:, :, 1] < 80)
    assert red_route.sum() > 500  # the route A-C, thick
    x, y = 20 + 5 * 50, 20 + 4 * 50  # camera B at (5, 1): grey and crossed out
    assert tuple(int(c) for c in img[y - 11, x]) == (90, 90, 90)  # grey disc, off the cross and the letter
    assert tuple(int(c) for c in img[y + 10, x + 10]) == (0, 0, 200)  # on the red cross
    ax, ay = 20 + 1 * 50, 20 + 4 * 50
    assert tuple(int(c) for c in img[ay - 11, ax]) == (200, 120, 40)  # a live camera
