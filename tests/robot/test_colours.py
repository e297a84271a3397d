"""`robot colours IMAGE --box`: a box drawn loosely round a target gives a class that finds the target, not the background."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from robot.cli import main
from vision.colour import ColourClassConfig, ColourSegmenter


@pytest.mark.parametrize("space", ["rgb", "lab", "yuv", "hsv"])
def test_loose_box_round_a_ball_learns_the_ball(space: str, tmp_path: Path, capsys) -> None:
    rng = np.random.default_rng(3)
    img = rng.integers(60, 200, (240, 320, 3), dtype=np.uint8)  # busy background
    cv2.circle(img, (160, 120), 15, (40, 40, 210), -1)  # a red ball, 30 px across
    path = tmp_path / "snap.png"
    cv2.imwrite(str(path), img)
    assert main(["colours", str(path), "--box", "144,104,33,33", "--space", space, "--name", "ball"]) == 0
    block = yaml.safe_load(capsys.readouterr().out)[0]
    assert block["name"] == "ball" and block["space"] == space
    _, masks = ColourSegmenter([ColourClassConfig(**block)]).masks(img)
    mask = next(iter(masks.values())) > 0
    ball = np.zeros(mask.shape, bool)
    cv2.circle(ball.view(np.uint8), (160, 120), 15, 1, -1)
    assert mask[ball].mean() > 0.9  # finds the ball
    assert mask[~ball].mean() < 0.05  # and hardly any of a random background (a naive box mean: 30-80 %)


def test_box_outside_the_image_is_a_clear_error(tmp_path: Path, capsys) -> None:
    path = tmp_path / "snap.png"
    cv2.imwrite(str(path), np.zeros((40, 40, 3), np.uint8))
    assert main(["colours", str(path), "--box", "30,30,20,20"]) == 2
    assert "outside the 40x40 image" in capsys.readouterr().err


def test_a_box_partly_outside_says_where_it_ends_and_what_to_give(tmp_path: Path, capsys) -> None:
    """Only its corner is outside: "outside the image" alone read as if the box missed the image."""
    path = tmp_path / "snap.png"
    cv2.imwrite(str(path), np.zeros((40, 40, 3), np.uint8))
    assert main(["colours", str(path), "--box", "30,30,20,20"]) == 2
    assert ("--box 30,30,20,20: reaches outside the 40x40 image (it ends at x 50, y 50); "
            "give a box inside the image") in capsys.readouterr().err


def test_a_target_coloured_like_its_background_is_warned_about(tmp_path: Path, capsys) -> None:
    # A red ball on a floor of the same red, the rest of the image red too: its colours say nothing.
    rng = np.random.default_rng(4)
    img = np.full((240, 320, 3), (40, 40, 210), np.uint8)
    img[:, :100] = rng.integers(60, 200, (240, 100, 3), dtype=np.uint8)  # some texture on one side
    cv2.circle(img, (160, 120), 15, (40, 40, 210), -1)
    path = tmp_path / "red.png"
    cv2.imwrite(str(path), img)
    assert main(["colours", str(path), "--box", "144,104,33,33"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "match" in err
    # the same ball on a busy background: no warning, and the share is small
    img = rng.integers(60, 200, (240, 320, 3), dtype=np.uint8)
    cv2.circle(img, (160, 120), 15, (40, 40, 210), -1)
    cv2.imwrite(str(path), img)
    assert main(["colours", str(path), "--box", "144,104,33,33"]) == 0
    err = capsys.readouterr().err
    assert "warning" not in err and "match" in err
