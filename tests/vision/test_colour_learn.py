"""Learning a colour class from a box or mask, and the config block it prints."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml
from hypothesis import given, settings, strategies as st

from core.schema import load
from vision.colour import ColourClassConfig, ColourSegmenter, channel_max
from vision.colour_learn import colour_class_yaml, learn_colour_class
from vision.types import Rect


def _scene(seed: int = 0, target=(40, 60, 200), noise: float = 6.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    img = np.zeros((120, 160, 3), np.float64)
    img[:] = (120, 140, 90)  # greenish-grey background
    img[:, 110:] = (200, 80, 60)  # a blue wall on the right
    cv2.circle(img, (60, 60), 25, target, -1)
    img += rng.normal(0, noise, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


@pytest.mark.parametrize("space", ["rgb", "lab", "yuv", "hsv"])
def test_learnt_class_finds_the_target_again_in_a_new_snapshot(space):
    cls = learn_colour_class(_scene(0), Rect(48, 48, 24, 24), space=space, name="ball")
    assert cls.space == space and cls.name == "ball"
    _, masks = ColourSegmenter([cls]).masks(_scene(1))  # fresh noise
    m = masks["ball"]
    disc = np.zeros(m.shape, np.uint8)
    cv2.circle(disc, (60, 60), 25, 255, -1)
    hit = np.count_nonzero(m & disc) / np.count_nonzero(disc)
    false = np.count_nonzero(m & ~disc) / np.count_nonzero(~disc)
    assert hit > 0.95
    assert false < 0.01


def test_mask_selects_pixels_and_intersects_with_the_box():
    img = _scene(2)
    disc = np.zeros(img.shape[:2], np.uint8)
    cv2.circle(disc, (60, 60), 20, 255, -1)
    by_mask = learn_colour_class(img, mask=disc, space="lab")
    by_box = learn_colour_class(img, box=Rect(50, 50, 20, 20), space="lab")
    assert np.allclose(by_mask.centre, by_box.centre, atol=3.0)
    # a box that takes in background too is pulled away, unless the mask trims it
    wide = learn_colour_class(img, box=Rect(20, 20, 90, 90), space="lab")
    trimmed = learn_colour_class(img, box=Rect(20, 20, 90, 90), mask=disc, space="lab")
    assert np.abs(np.subtract(wide.centre, by_mask.centre)).max() > 10
    assert np.allclose(trimmed.centre, by_mask.centre, atol=0.5)


def test_red_across_the_hue_seam_is_centred_on_the_seam():
    hsv = np.zeros((20, 20, 3), np.uint8)
    hsv[..., 1:] = 220
    hsv[:, :10, 0] = 177
    hsv[:, 10:, 0] = 2
    img = cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
    cls = learn_colour_class(img, space="hsv", spread=2.0)
    h = cls.centre[0]
    assert min(h, 180 - h) < 2.0  # near 0/180, not near 90
    assert cls.contains([178, 220, 220]) and cls.contains([2, 220, 220]) and not cls.contains([20, 220, 220])


def test_bad_requests_are_named():
    img = _scene()
    with pytest.raises(ValueError, match="outside the 160x120 image"):
        learn_colour_class(img, Rect(500, 500, 10, 10))
    with pytest.raises(ValueError, match="empty"):
        learn_colour_class(img, Rect(5, 5, 0, 10))
    with pytest.raises(ValueError, match="no pixels"):
        learn_colour_class(img, Rect(0, 0, 10, 10), mask=np.zeros(img.shape[:2], np.uint8))
    with pytest.raises(ValueError, match="space"):
        learn_colour_class(img, space="cmyk")
    with pytest.raises(ValueError, match="mask is 3x3"):
        learn_colour_class(img, mask=np.ones((3, 3), np.uint8))


def test_yaml_block_text():
    cls = ColourClassConfig("ball", "yuv", [100.0, 170.25], [8.0, 12.5], [8.0, 12.5])
    assert colour_class_yaml(cls) == (
        "# yuv channels: U, V (OpenCV 8-bit)\n"
        '- name: "ball"\n'
        "  space: yuv\n"
        "  centre: [100.0, 170.2]\n"
        "  lower: [8.0, 12.5]\n"
        "  upper: [8.0, 12.5]\n")


_names = st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=1, max_size=12).filter(lambda s: s.strip())


@settings(max_examples=80, deadline=None)
@given(name=_names, space=st.sampled_from(["rgb", "lab", "yuv", "hsv"]), data=st.data())
def test_yaml_block_round_trips_through_the_config_loader(name, space, data):
    k = 2 if space == "yuv" else 3
    centre = [data.draw(st.floats(0, channel_max(space, i))) for i in range(k)]
    lower = data.draw(st.lists(st.floats(0, 100), min_size=k, max_size=k))
    upper = data.draw(st.lists(st.floats(0, 100), min_size=k, max_size=k))
    centre = [min(round(c, 1), channel_max(space, i)) for i, c in enumerate(centre)]
    cls = ColourClassConfig(name, space, centre, [round(v, 1) for v in lower], [round(v, 1) for v in upper])
    parsed = yaml.safe_load(colour_class_yaml(cls))
    assert isinstance(parsed, list) and len(parsed) == 1
    back = load(ColourClassConfig, parsed[0])
    assert back == cls
