"""The rendered camera against real frames: its image statistics fall within the real set's spread (issue 12 point 1).

Real frames: the development set (../shared/data/sequences, OTB video with a box per frame), measured by
`bench/camera_realism.py`. Asserted are the statistics the camera governs: noise level, sharpness, JPEG
blockiness, and per region (target box, background) the brightness (HSV value) and the per-channel
spread (standard deviation: contrast and texture), each the median over frames of the default world at
every lighting level. Not asserted, printed by the bench: the mean colour and saturation of the regions,
which are the world's paint (a saturated red ball, a grey-beige room), not the camera's doing.
"""

from __future__ import annotations

import pytest

from bench import camera_realism as cr

CAMERA_STATS = ["noise", "blockiness", "sharpness", "target value", "background value"] + [
    f"{region} std {ch}" for region in ("target", "background") for ch in "rgb"]
IDEAL = ("camera.auto_exposure.enabled=false", "camera.auto_white_balance.enabled=false", "camera.motion_blur=false",
         "camera.defocus=0", "camera.vignetting=0", "camera.distortion.k1=0", "camera.jpeg_quality=0",
         "camera_noise.shot=0", "room.floor.grain=0", "room.wall_grain=0", "targets.0.gloss=0")


@pytest.fixture(scope="module")
def real() -> list[dict[str, float]]:
    root = cr.default_sequences()
    if not root.is_dir():
        pytest.skip(f"{root}: the real sequences are not on this machine")
    return cr.real_stats(root)


def _outside(real, overrides=()) -> list[str]:
    rendered = {lv: cr.rendered_stats(lv, overrides, frames=24) for lv in cr.LIGHT_LEVELS}
    rows = {c.key: c for c in cr.compare(real, rendered)}
    return [f"{k} at brightness {lv}: {rows[k].rendered[lv]:.2f} not in [{rows[k].low:.2f}, {rows[k].high:.2f}]"
            for k in CAMERA_STATS for lv in cr.LIGHT_LEVELS if not rows[k].inside(lv)]


def test_rendered_frames_fall_within_the_real_spread_at_every_light_level(real):
    assert _outside(real) == []


def test_the_ideal_camera_does_not(real):
    """The comparison tells cameras apart: flat paint and a clean sensor leave the background too uniform."""
    out = _outside(real, IDEAL)
    assert any(o.startswith("background std") for o in out), out


def test_the_statistics_see_what_they_measure():
    import cv2
    import numpy as np

    rng = np.random.default_rng(0)
    flat = np.full((96, 128, 3), 120, np.uint8)
    noisy = np.clip(flat + rng.normal(0, 3.0, flat.shape), 0, 255).astype(np.uint8)
    assert cr.noise_level(cv2.cvtColor(flat, cv2.COLOR_BGR2GRAY)) == 0.0
    assert cr.noise_level(noisy[:, :, 0]) == pytest.approx(3.0, rel=0.1)
    ramp = (np.add.outer(np.arange(96), np.arange(128)) % 256).astype(np.uint8)
    jpeg = cv2.imdecode(cv2.imencode(".jpg", noisy, [cv2.IMWRITE_JPEG_QUALITY, 30])[1], cv2.IMREAD_GRAYSCALE)
    assert cr.blockiness(ramp) == pytest.approx(1.0, abs=0.02) and cr.blockiness(jpeg) > 1.1
