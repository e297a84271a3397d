"""The simulated camera's model (fakes/camera_model.py): each effect does what a real camera's does, and its key turns it off."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fakes.camera_model import Lens, line_kernel, noise_sigma_table
from fakes.render import Renderer
from fakes.textures import grain_texture
from fakes.world import World
from fakes.world_file import world_from_dict

W, H, HFOV = 160, 120, math.radians(60)
OFF = {"auto_exposure": {"enabled": False}, "auto_white_balance": {"enabled": False}, "motion_blur": False,
       "defocus": 0.0, "vignetting": 0.0, "distortion": {"k1": 0.0, "k2": 0.0}, "jpeg_quality": 0}


def _world(camera=None, noise=(0.0, 0.0), targets=(), lighting=None, room=None, robot=(1.0, 3.0, 0.0)) -> World:
    data = {"robot": {"x": robot[0], "y": robot[1], "theta": robot[2]}, "targets": list(targets),
            "camera_noise": {"sigma": noise[0], "shot": noise[1]}, "camera": dict(OFF, **(camera or {})),
            "room": room or {"wall_grain": 0.0, "floor": {"grain": 0.0}}}
    if lighting:
        data["lighting"] = lighting
    w = World(world_from_dict(data), seed=5)
    w.head.height = 0.5
    return w


def _ball(x, y, z=None, colour=(220, 30, 30), gloss=0.0, speed=0.0, to=None):
    t = {"name": "ball", "colour": list(colour), "size": 0.3, "gloss": gloss,
         "path": {"waypoints": [[x, y]] + ([to] if to else []), "speed": speed, "loop": False}}
    if z is not None:
        t["height"] = z
    return t


def _run(r: Renderer, t0: float, t1: float, fps: float = 30.0):
    img = None
    for k in range(int(round((t1 - t0) * fps)) + 1):
        img = r.render(t0 + k / fps)
    return img


def test_auto_exposure_brings_a_dim_room_to_its_target_with_its_lag():
    w = _world({"auto_exposure": {"enabled": True, "target": 110.0, "time_constant": 0.3}},
               lighting={"brightness": 0.4})
    r = Renderer(w, W, H, HFOV)
    first = r.render(0.0)[0].mean()
    e0 = r.camera.exposure
    r.render(0.3)  # one time constant later: the loop has closed 1 - 1/e of its (log) gap
    want = 110.0 / first  # about: the mean scales with the exposure
    closed = math.log(r.camera.exposure / e0) / math.log(want)
    assert closed == pytest.approx(1 - math.exp(-1), abs=0.08)
    settled = _run(r, 0.3, 3.0)[0]
    assert first < 60 and settled.mean() == pytest.approx(110.0, abs=8)
    t, gain = r.camera.exposure_split()
    assert t == pytest.approx(w.spec.camera.auto_exposure.max_exposure) and gain > 1.3  # time first, then gain
    fixed = Renderer(_world(lighting={"brightness": 0.4}), W, H, HFOV)
    assert abs(_run(fixed, 0.0, 3.0)[0].mean() - first) < 2  # off: the dim room stays dim


def test_the_exposure_lags_a_sudden_change_of_light():
    lamp = {"brightness": 1.0, "drift": {"amplitude": 0.5, "period": 20.0}}
    r = Renderer(_world({"auto_exposure": {"enabled": True, "time_constant": 0.5}}, lighting=lamp), W, H, HFOV)
    means = [r.render(t / 30.0)[0].mean() for t in range(0, 300)]
    # the light swings +-50 % over 20 s; the loop holds the picture near its target, a little behind
    assert max(means[60:]) - min(means[60:]) < 0.25 * np.mean(means[60:])


def test_noise_grows_with_gain_in_the_dark():
    lo, hi = noise_sigma_table(2.0, 2.5, 1.0), noise_sigma_table(2.0, 2.5, 4.0)
    assert np.all(hi > lo)
    assert lo[0] == pytest.approx(2.0, rel=1e-3)  # read noise as given in the darks (no signal, no shot noise)
    assert 2.5 < lo[128] < 2.7  # shot noise as given at mid grey, plus the read noise the curve compresses there

    def frame_noise(brightness):
        w = _world({"auto_exposure": {"enabled": True}}, noise=(2.0, 2.5), lighting={"brightness": brightness})
        r = Renderer(w, W, H, HFOV)
        _run(r, 0.0, 2.0)
        a, b = r.render(2.0)[0].astype(float), r.render(2.0)[0].astype(float)  # same scene, new noise
        return np.std(a - b) / math.sqrt(2), r.camera.exposure_split()[1]

    (n_bright, g_bright), (n_dim, g_dim) = frame_noise(1.0), frame_noise(0.25)
    assert g_dim > 2 * g_bright and n_dim > 1.4 * n_bright


def test_white_balance_takes_out_a_warm_light_slowly():
    warm = {"colour": [1.0, 0.85, 0.6]}
    w = _world({"auto_white_balance": {"enabled": True, "time_constant": 1.0, "strength": 1.0}}, lighting=warm,
               room={"wall_colour": [180, 180, 180], "floor": {"colour_a": [150, 150, 150], "colour_b": [110, 110, 110],
                                                               "grain": 0.0}, "wall_grain": 0.0})
    r = Renderer(w, W, H, HFOV)
    b0, g0, r0 = r.render(0.0)[0].reshape(-1, 3).mean(0)
    b1, g1, r1 = _run(r, 1 / 30, 1.0)[0].reshape(-1, 3).mean(0)
    b2, g2, r2 = _run(r, 1.0, 6.0)[0].reshape(-1, 3).mean(0)
    assert r0 / b0 > 1.5  # the grey room looks warm at first
    assert r0 / b0 > r1 / b1 > r2 / b2 and r2 / b2 == pytest.approx(1.0, abs=0.06)  # corrected, with a lag


def test_turning_blurs_the_frame_along_the_turn_and_the_exposure_sets_how_much():
    def sharpness(motion_blur, turn):
        w = _world({"motion_blur": motion_blur}, room={"wall_grain": 0.3, "floor": {"grain": 0.4}})
        r = Renderer(w, W, H, HFOV)
        r.render(0.0)
        w.body.theta += turn
        img = r.render(1 / 30)[0]
        grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(float)
        return np.abs(np.diff(grey, axis=1)).mean(), np.abs(np.diff(grey, axis=0)).mean()

    still_h, still_v = sharpness(True, 0.0)
    turn_h, turn_v = sharpness(True, 0.05)  # 1.5 rad/s: 20 ms x 1.5 rad/s x 139 px/rad = 4 px of streak
    off_h, _ = sharpness(False, 0.05)
    assert turn_h < 0.6 * still_h and turn_h / still_h < 0.7 * (turn_v / still_v)  # most across the turn
    assert off_h > 0.9 * still_h


def test_a_moving_target_is_streaked_along_its_motion():
    def ball_extent(speed):
        w = _world({"motion_blur": True, "auto_exposure": {"enabled": True, "unit_exposure": 0.03}},
                   targets=[_ball(3.0, 4.5, 0.5, speed=speed, to=[3.0, 0.5])])
        r = Renderer(w, W, H, HFOV)
        w.step(0.5)
        img, _, truth = r.render(w.time)
        b, g, rr = (img[:, :, k].astype(int) for k in range(3))
        red = (rr > 2 * g + 15) & (rr > 2 * b + 15)
        soft = ((rr - g) > 10) & ~red  # the smear: partly red
        return int(np.count_nonzero(soft)), truth

    sharp, _ = ball_extent(0.0)
    smeared, truth = ball_extent(3.0)  # 3 m/s across the view at 2 m
    assert truth.target(0).speed > 2.5 and smeared > 2 * max(sharp, 5)


def test_vignetting_darkens_the_corners_by_its_share():
    w = _world({"vignetting": 0.3}, room={"wall_texture": False, "wall_grain": 0.0, "floor": {"grain": 0.0}})
    plain = _world(room={"wall_texture": False, "wall_grain": 0.0, "floor": {"grain": 0.0}})
    a, b = (Renderer(x, W, H, HFOV).render(0.0)[0].astype(float) for x in (w, plain))
    ratio = a[1:4, 1:4].mean() / b[1:4, 1:4].mean()
    assert ratio == pytest.approx(0.7, abs=0.04) and a[H // 2, W // 2].mean() == pytest.approx(b[H // 2, W // 2].mean(), abs=1)


def test_lens_distortion_moves_a_ball_in_the_corner_and_truth_goes_with_it():
    ball = _ball(3.0, 3.9, 0.95, colour=(220, 30, 30))  # up and left, near the corner
    found = {}
    for k1 in (0.0, -0.15):
        w = _world({"distortion": {"k1": k1, "k2": 0.0}}, targets=[ball])
        img, depth, truth = Renderer(w, W, H, HFOV).render(0.0)
        b, g, r = (img[:, :, k].astype(int) for k in range(3))
        m = cv2.moments(((r > 2 * g + 20) & (r > 2 * b + 20)).astype(np.uint8), binaryImage=True)
        u, v = m["m10"] / m["m00"], m["m01"] / m["m00"]
        tp = truth.target(0)
        assert abs(u - tp.centre[0]) < 1.0 and abs(v - tp.centre[1]) < 1.0
        x, y, bw, bh = tp.box
        assert x - 1 <= u <= x + bw + 1 and y - 1 <= v <= y + bh + 1
        found[k1] = (u, v)
    (u0, v0), (u1, v1) = found[0.0], found[-0.15]
    cx, cy = (W - 1) / 2, (H - 1) / 2
    assert math.hypot(u1 - cx, v1 - cy) < math.hypot(u0 - cx, v0 - cy) - 2  # barrel: pulled towards the centre


def test_lens_maps_invert_the_forward_model():
    from core.types import Intrinsics

    intr = Intrinsics.from_fov(W, H, HFOV)
    lens = Lens(-0.1, 0.02)
    m1, m2 = lens.maps(intr)
    mx, my = cv2.convertMaps(m1, m2, cv2.CV_32FC1)
    u, v = lens.distort(mx, my, intr)  # the ideal pixel each output pixel shows lands on that output pixel
    assert np.abs(u - np.arange(W)[None, :]).max() < 0.05 and np.abs(v - np.arange(H)[:, None]).max() < 0.05


@settings(max_examples=60, deadline=None)
@given(st.floats(-0.6, 0.6), st.floats(-0.3, 0.3), st.integers(0, 2**32 - 1), st.floats(0.02, 0.6))
def test_the_silhouettes_box_from_its_end_pixels_is_the_box_from_all_of_them_through_an_orderly_lens(
        k1, k2, seed, fill):
    """Truth's shortcut: through a lens that keeps rows and columns in order, the distorted extremes of a
    pixel set are those of its rows' and columns' end pixels; a lens that does not is told apart."""
    from core.types import Intrinsics
    from fakes.frame_truth import _extremes

    intr = Intrinsics.from_fov(W, H, HFOV)
    lens = Lens(k1, k2)
    rng = np.random.default_rng(seed)
    mask = np.zeros((H, W), bool)
    y0, x0 = rng.integers(0, H - 2), rng.integers(0, W - 2)
    y1, x1 = rng.integers(y0 + 1, H + 1), rng.integers(x0 + 1, W + 1)
    mask[y0:y1, x0:x1] = rng.random((y1 - y0, x1 - x0)) < fill  # ragged: holes and stray pixels
    mask[y0, x0] = True
    u, v = lens.distort(np.arange(W, dtype=float)[None, :], np.arange(H, dtype=float)[:, None], intr)
    orderly = bool(np.all(np.diff(u, axis=1) > 0) and np.all(np.diff(v, axis=0) > 0))
    assert lens.monotone(intr) == orderly
    if orderly:
        ys, xs = np.nonzero(mask)
        ey, ex = _extremes(mask)
        assert mask[ey, ex].all()
        ua, va = lens.distort(xs, ys, intr)
        ue, ve = lens.distort(ex, ey, intr)
        assert (ue.min(), ue.max(), ve.min(), ve.max()) == (ua.min(), ua.max(), va.min(), va.max())


def test_jpeg_compression_leaves_its_blocks():
    from bench.camera_realism import blockiness

    def block(q):
        w = _world({"jpeg_quality": q}, noise=(2.0, 2.5), room={"wall_grain": 0.3, "floor": {"grain": 0.4}})
        return blockiness(cv2.cvtColor(Renderer(w, 320, 240, HFOV).render(0.0)[0], cv2.COLOR_BGR2GRAY))

    assert block(0) == pytest.approx(1.0, abs=0.03) and block(60) > 1.08


def test_a_glossy_ball_has_a_white_highlight_and_a_matte_one_none():
    def render(gloss):
        return Renderer(_world(targets=[_ball(2.5, 3.0, 0.5, gloss=gloss)]), W, H, HFOV).render(0.0)[0].astype(int)

    matte, glossy = render(0.0), render(0.6)
    on_ball = (matte[:, :, 2] > 2 * matte[:, :, 1] + 20) & (matte[:, :, 2] > 2 * matte[:, :, 0] + 20)
    b0, g0, r0 = matte[on_ball].max(0)
    b1, g1, r1 = glossy[on_ball].max(0)
    assert g0 < 60 and b0 < 60 and g1 > g0 + 60 and b1 > b0 + 60  # the light's colour shows on the gloss


def test_textures_are_seeded_cached_and_grain_the_floor():
    a, b, c = grain_texture(1), grain_texture(1), grain_texture(2)
    assert a is b and not np.array_equal(a, c) and abs(float(a.mean())) < 1e-3 and float(a.std()) == pytest.approx(1, 0.05)
    flat = _world(room={"wall_grain": 0.0, "floor": {"texture": "plain", "grain": 0.0}})
    grainy = _world(room={"wall_grain": 0.0, "floor": {"texture": "plain", "grain": 0.3}})
    f0, f1 = (Renderer(x, W, H, HFOV).render(0.0)[0][H - 30:, :].astype(float) for x in (flat, grainy))
    assert f0.reshape(-1, 3).std(0).max() < 2 and f1.reshape(-1, 3).std(0).min() > 5


def test_line_kernels_sum_to_one_and_have_the_streak_length():
    for length in (1.0, 2.5, 7.0):
        k = line_kernel(length, 0.0)
        assert k.sum() == pytest.approx(1.0) and k.max() <= 1.0
        assert np.count_nonzero(k > 1e-3) in (math.ceil(length), math.ceil(length) + 1)


def test_realistic_frames_are_deterministic_and_the_exposure_loop_advances_on_the_frames_drawn():
    from fakes.world_file import DEFAULT_WORLD, load_world

    spec = load_world(DEFAULT_WORLD)
    a, b, c = (Renderer(World(spec), W, H, HFOV) for _ in range(3))
    for t in (0.0, 0.1, 0.2, 0.3):
        fa, fb = a.render(t), b.render(t)
        assert np.array_equal(fa[0], fb[0]) and fa[2] == fb[2]
    c.render(0.0)
    c.render(0.3)  # drew two of the four frames: its loop is elsewhere
    assert c.camera.exposure != a.camera.exposure


def test_a_streak_of_no_finite_length_is_no_streak_and_a_huge_one_is_cut_to_the_picture():
    """A motion of NaN or infinite px used to end the frame in an IndexError from an empty kernel (random
    person worlds on the pwm config stopped part way)."""
    w = _world({"motion_blur": True, "defocus": 0.0})
    cm = Renderer(w, W, H, HFOV).camera
    for bad in (math.nan, math.inf, -math.inf):
        kx, ky = cm.blur_kernels(bad, 3.0)
        assert np.isfinite(kx).all() and kx.sum() == pytest.approx(1.0) and len(kx) <= 3
        assert np.count_nonzero(ky > 1e-3) in (3, 4)
    kx, _ = cm.blur_kernels(1e9, 0.0)
    assert len(kx) <= 2 * max(W, H) + 3  # not a billion taps
