"""The followed target's appearance model (issue 11): its parts on images with a known answer."""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vision.cf_features import CHANNELS, ORIENTATIONS, crop_resize, hog_cells
from vision.colour_model import ColourModel, learn_from_box
from vision.config import ModelConfig
from vision.scale_filter import ScaleFilter
from vision.target_model import TargetModel
from vision.types import Rect


def textured(h: int, w: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    small = rng.integers(0, 255, (h // 6 + 2, w // 6 + 2, 3), dtype=np.uint8)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_CUBIC)


def room(h: int = 240, w: int = 320, seed: int = 0) -> np.ndarray:
    """A dim, mildly textured background (a wall, a floor)."""
    return cv2.convertScaleAbs(textured(h, w, seed), alpha=0.3, beta=70)


def scene(cx: float, cy: float, r: float = 18.0, seed: int = 0, w: int = 320, h: int = 240) -> np.ndarray:
    img = room(h, w, seed)
    cv2.circle(img, (int(round(cx * 16)), int(round(cy * 16))), int(round(r * 16)), (30, 120, 230), -1,
               cv2.LINE_AA, 4)
    cv2.line(img, (int(cx - r * 0.7), int(cy)), (int(cx + r * 0.7), int(cy)), (20, 20, 20), 3)  # some shape
    return img


def test_hog_cells_put_a_vertical_edge_in_the_horizontal_gradient_bin():
    g = np.zeros((32, 32), np.float32)
    g[:, 16:] = 1.0  # an edge across x: the gradient points along x (orientation 0)
    f = hog_cells(g, 4)
    assert f.shape == (1, CHANNELS, 8, 8)
    col = f[0, :ORIENTATIONS, :, 3:5].sum(axis=(1, 2))
    assert int(np.argmax(col)) == 0 and col[0] > 5 * col[ORIENTATIONS // 2]
    assert np.allclose(f[0, ORIENTATIONS, :, :3], -0.5) and np.allclose(f[0, ORIENTATIONS, :, 5:], 0.5)


def test_hog_cells_split_a_gradient_between_its_two_nearest_bins_linearly():
    # a ramp at 30 degrees: 1.5 bins of 20 degrees, so half its magnitude in bin 1 and half in bin 2
    ys, xs = np.mgrid[0:32, 0:32].astype(np.float32)
    a = math.radians(30.0)
    g = 0.01 * (xs * math.cos(a) + ys * math.sin(a))
    cell = hog_cells(g, 4)[0, :ORIENTATIONS, 3, 3]
    assert cell[1] == pytest.approx(cell[2], rel=1e-3) and cell[1] > 0
    assert np.allclose(np.delete(cell, [1, 2]), 0.0, atol=1e-6)


@pytest.mark.parametrize("ratio", [2.3, 3.7, 7.9])
def test_crop_resize_averages_a_large_region_instead_of_aliasing(ratio):
    # a one-pixel checkerboard shrunk several times must come out an even grey, not a beat pattern
    board = ((np.indices((400, 400)).sum(axis=0) % 2) * 255).astype(np.uint8)
    img = np.dstack([board] * 3)
    out = crop_resize(img, 200.0, 200.0, 40 * ratio, 40 * ratio, 40, 40)
    assert abs(float(out.mean()) - 127.5) < 6 and float(out.std()) < 12


def test_colour_model_back_projects_each_new_patch_not_the_last_one():
    m = ColourModel()
    a = np.zeros((20, 20, 3), np.uint8)
    a[5:15, 5:15] = (30, 120, 230)
    inner = np.zeros((20, 20), bool)
    inner[5:15, 5:15] = True
    m.learn(a, inner, ~inner)
    assert m.likelihood(a)[10, 10] > 0.9
    b = np.zeros_like(a)  # another array, all background colour
    assert float(m.likelihood(b).max()) < 0.1


@settings(max_examples=30, deadline=None)
@given(st.floats(-50, 400), st.floats(-50, 300), st.floats(1, 200), st.floats(1, 200), st.integers(4, 64))
def test_crop_resize_gives_the_asked_size_anywhere_even_off_the_image(cx, cy, w, h, out):
    img = textured(240, 320)
    p = crop_resize(img, cx, cy, w, h, out, out + 3)
    assert p.shape == (out + 3, out, 3) and p.dtype == np.uint8


def test_colour_model_scores_the_object_above_its_ring_and_pushes_distractors_down():
    img = textured(240, 320)
    cv2.circle(img, (160, 120), 15, (30, 120, 230), -1)
    m = learn_from_box(img, Rect(145, 105, 31, 31))
    lik = m.likelihood(img)
    assert lik[120, 160] > 0.8 and np.median(lik[:60]) < 0.3
    assert m.frame_share(img, (145, 105, 31, 31)) < 0.05
    # a same-coloured blob counted as a distractor: its colour falls below even odds
    patch = img[60:180, 100:220].copy()
    fg = np.zeros(patch.shape[:2], bool)
    fg[50:70, 50:70] = True
    dis = np.zeros_like(fg)
    dis[5:25, 5:25] = True
    patch[5:25, 5:25] = (30, 120, 230)
    plain, pushed = ColourModel(), ColourModel(distractor_weight=3.0)
    plain.learn(patch, fg, ~fg)
    pushed.learn(patch, fg, ~fg, dis)
    assert pushed.likelihood(patch)[60, 60] < plain.likelihood(patch)[60, 60]


def test_scale_filter_finds_a_grown_target():
    img = textured(240, 320, 2)
    sf = ScaleFilter((40.0, 40.0), scales=17, step=1.03)
    sf.learn(img, (160.0, 120.0), (40.0, 40.0))
    big = cv2.resize(img, None, fx=1.09, fy=1.09, interpolation=cv2.INTER_LINEAR)
    c = (160.0 * 1.09 + 0.045, 120.0 * 1.09 + 0.045)
    f, steps = sf.estimate(big, c, (40.0, 40.0))
    assert 1.05 <= f <= 1.13 and steps in (2, 3, 4)


def test_model_follows_a_moving_target_with_its_own_box_and_says_lost_when_it_is_gone():
    m = TargetModel(ModelConfig(), scene(100, 120), Rect(82, 102, 37, 37))
    for i in range(1, 30):
        x = 100 + 3 * i
        st_ = m.step(scene(x, 120))
        assert not st_.lost and st_.confidence >= ModelConfig().lost
        # a filter lags a target crossing a still background at first (the background in its window
        # matches where the target was), within a fifth of the box
        assert math.dist(st_.centre, (x, 120)) < 0.2 * 37
        b = st_.box
        assert abs(b.w - 37) <= 4 and abs(b.h - 37) <= 4
    gone = room()  # the same background, no target
    confs = [m.step(gone).confidence for _ in range(3)]
    assert min(confs) < ModelConfig().lost and m.lost


def _lost_after_following() -> tuple[ModelConfig, TargetModel]:
    """A model that followed the target 7 frames near (60, 60) and lost it when it left the room empty."""
    cfg = ModelConfig()
    m = TargetModel(cfg, scene(60, 60), Rect(42, 42, 37, 37))
    for i in range(1, 8):
        m.step(scene(60 + i, 60))
    for _ in range(2):
        m.step(room())
    assert m.lost
    return cfg, m


def test_lost_model_finds_the_target_again_elsewhere_and_verifies_before_relocking():
    cfg, m = _lost_after_following()
    # the target is back far from where it was lost (219 px, 5.9 of its sides); the search widens to it,
    # and the reach (`reach` sides per lost frame) lets it re-lock there after about 59 lost frames
    relocked_at = _frames_to_relock(m, scene(250, 180), 150)
    assert relocked_at is not None and relocked_at >= 1  # verified on a second frame first
    assert math.dist(m.centre, (250, 180)) < 4.0


def test_lost_model_does_not_relock_on_a_look_alike_beyond_its_reach_but_on_the_target_near_it():
    """While lost, a look-alike (here the target itself) far from where the target was last seen is not
    re-locked on before the target can have got there (`reach` of its larger side per lost frame); the
    target coming back out from behind the occluder, near where it went, is re-locked on at once."""
    cfg, m = _lost_after_following()
    for _ in range(20):  # 219 px away: 5.9 sides, out of reach for the first 59 lost frames
        st_ = m.step(scene(250, 180))
        assert st_.lost and st_.confidence < cfg.lost
    for i in range(6):
        if not m.step(scene(72, 62)).lost:
            break
    assert not m.lost
    for _ in range(3):
        st_ = m.step(scene(72, 62))
    assert not st_.lost and math.dist(m.centre, (72, 62)) < 4.0


def _frames_to_relock(m: TargetModel, frame: np.ndarray, most: int) -> int | None:
    """Lost frames the model takes on `frame`, shown again and again, before it re-locks (None: not in `most`)."""
    for i in range(most):
        if not m.step(frame).lost:
            return i
    return None


def _settled_with_its_pixels() -> tuple[ModelConfig, TargetModel, np.ndarray, np.ndarray, np.random.Generator]:
    """A model that followed the target 10 frames then held it still 5, the frame, the target's own pixels
    (the occluder tests' material) and the generator that shuffles them."""
    cfg = ModelConfig()
    m = TargetModel(cfg, scene(100, 120), Rect(82, 102, 37, 37))
    for i in range(1, 10):
        assert not m.step(scene(100 + i, 120)).lost
    for _ in range(5):
        assert not m.step(scene(110, 120)).lost
    cover = scene(110, 120)
    return cfg, m, cover, cover[102:139, 92:129].reshape(-1, 3), np.random.default_rng(3)


def test_an_occluder_of_the_targets_own_colours_is_lost_on_the_frame_its_psr_collapses():
    """A patch of the target's own pixels, shuffled (all its colours, none of its shape), in front of it:
    the colour score stays the target's, the PSR falls to a fifth in one frame. The fall alone puts the
    frame below `lost` (`psr_drop`), so the patch is never learnt; by the usual levels alone it scored
    0.21, above `lost`, and was learnt and followed with a rising confidence."""
    cfg, m, cover, pix, rng = _settled_with_its_pixels()
    cover[70:170, 60:160] = pix[rng.integers(0, len(pix), 100 * 100)].reshape(100, 100, 3)
    for _ in range(3):
        st_ = m.step(cover)
        assert st_.lost and st_.confidence < cfg.lost
        assert st_.colour_ratio > 0.8  # the colours are the target's: the fall of the PSR is what says so


def test_a_still_occluder_of_the_targets_colours_is_lost_on_every_hidden_frame_and_the_target_found_after():
    """A still textured patch made of blocks of the target's own pixels (its colours, a texture of its
    own) held in front of it for 15 frames: its PSR is a third of the target's, its colour score as
    good as hers. The one-frame fall says lost, and the lost model does not re-lock on the patch (it
    scores enough for `relock`, but its window is the same pixels as on the frame the PSR fell); when
    the patch goes, the target is found again where it is. Before, the fall only scaled the confidence
    (0.26, above `lost`): the patch was learnt and followed at a confidence climbing to 0.64."""
    cfg, m, cover, pix, rng = _settled_with_its_pixels()
    blocks = pix[rng.integers(0, len(pix), 10 * 10)].reshape(10, 10, 3)
    cover[70:170, 60:160] = cv2.resize(blocks, (100, 100), interpolation=cv2.INTER_NEAREST)
    for _ in range(15):
        st_ = m.step(cover)
        assert st_.lost and st_.confidence < cfg.lost
        assert st_.colour_ratio > 0.9  # the colours are the target's
    back = _frames_to_relock(m, scene(112, 121), 3)
    assert back is not None
    for _ in range(3):
        st_ = m.step(scene(112, 121))
        assert not st_.lost and st_.confidence >= cfg.lost
        assert math.dist(st_.centre, (112, 121)) < 37 / 3


def test_a_lost_model_relocks_on_a_still_target_once_its_psr_is_back_even_with_its_colours_changed():
    """After a loss on a fall, a candidate whose PSR is back to `recover` of the usual level is the
    target even if its colours changed while it was hidden (stage lights): here the whole frame is
    shown with its colour channels swapped when the occluder goes, so its colour score is low, and it
    is re-locked on all the same (before, the colour score held the confidence below `relock`)."""
    cfg = ModelConfig()
    m = TargetModel(cfg, scene(100, 120), Rect(82, 102, 37, 37))
    for i in range(1, 10):
        assert not m.step(scene(100 + i, 120)).lost
    cover = scene(109, 120)
    cover[70:170, 60:160] = textured(100, 100, seed=9)
    assert m.step(cover).lost
    relit = np.ascontiguousarray(scene(109, 120)[:, :, ::-1])  # orange turned blue: colours it never showed
    states = [m.step(relit) for _ in range(4)]
    back = next(s_ for s_ in states if not s_.lost)
    assert back.colour_ratio < 0.5 and back.confidence >= cfg.relock
    assert math.dist(back.centre, (109, 120)) < 37 / 3


def test_box_stays_inside_the_image_when_the_target_leaves_it():
    m = TargetModel(ModelConfig(), scene(300, 120), Rect(282, 102, 37, 37))
    for i in range(1, 15):
        b = m.step(scene(300 + 3 * i, 120)).box
        assert b.x >= 0 and b.y >= 0 and b.x + b.w <= 320 and b.y + b.h <= 240 and not b.empty


def test_bad_box_and_bad_config_are_named():
    with pytest.raises(ValueError, match="outside"):
        TargetModel(ModelConfig(), room(), Rect(400, 10, 20, 20))
    with pytest.raises(ValueError, match="relock"):
        ModelConfig(lost=0.5, relock=0.4)


def test_sparse_updates_learn_every_third_confident_frame_at_the_compounded_rate():
    """learn_every=3 (the default): frames 1 and 2 leave the filter as it was, frame 3 blends in the
    target with 1 - (1 - cf_rate)^3, which is what three single updates on the same view would give."""
    cfg = ModelConfig(scales=1)
    assert cfg.learn_every == 3
    views = [scene(100 + 2 * i, 120) for i in range(4)]
    m = TargetModel(cfg, views[0], Rect(82, 102, 37, 37))
    before = m._num.copy()
    for i in (1, 2):
        assert not m.step(views[i]).lost
        assert np.array_equal(m._num, before), f"the filter learnt on frame {i}"
    assert not m.step(views[3]).lost
    assert not np.array_equal(m._num, before)
    # the compounded rate: the same frame learnt once with frames=3 and three times with frames=1
    a = TargetModel(cfg, views[0], Rect(82, 102, 37, 37))
    b = TargetModel(cfg, views[0], Rect(82, 102, 37, 37))
    a._learn(views[1], frames=3)
    for _ in range(3):
        b._learn(views[1], frames=1)
    assert np.allclose(a._num, b._num, rtol=1e-4, atol=1e-6)
    assert np.allclose(a.colour.fg, b.colour.fg, rtol=1e-4, atol=1e-7)


def test_confidence_ranks_frames_below_the_usual_levels_instead_of_saturating():
    """The default confidence falls as soon as the PSR or the colour score drops below the target's own
    usual level (the bench's right/wrong split needs a ranking, not 1.0 on nearly every frame)."""
    m = TargetModel(ModelConfig(), scene(100, 120), Rect(82, 102, 37, 37))
    m._levels_set, m._psr_avg, m._colour_avg = True, 15.0, 0.8
    assert m._confidence(15.0, 0.8) == pytest.approx(1.0)
    assert m._confidence(12.0, 0.8) == pytest.approx(0.8)  # 80 % of the usual PSR
    assert m._confidence(12.0, 0.6) == pytest.approx(0.6)  # and 75 % of the usual colour score
    assert m._confidence(30.0, 1.0) == pytest.approx(1.0)  # capped above
    assert m._confidence(2.0, 0.8) < ModelConfig().lost  # a PSR of 2 against 15: lost


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 9), st.integers(1, 9), st.integers(0, 2 ** 32 - 1))
def test_joint_colour_bin_is_each_channels_top_four_bits_b_g_r(h, w, seed):
    from vision.colour_model import bin_index

    p = np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)
    q = p.astype(np.int64) >> 4
    want = q[..., 0] * 256 + q[..., 1] * 16 + q[..., 2]
    assert np.array_equal(bin_index(p), want)
    assert np.array_equal(bin_index(p[:, ::-1]), want[:, ::-1])  # a strided view too


def test_step_reports_what_its_confidence_is_made_of():
    """Each tracked step carries the uncapped PSR and colour ratios against the usual levels and the
    merged peak (the bench fits a learnt confidence on them): the confidence is their capped product."""
    m = TargetModel(ModelConfig(), scene(100, 120), Rect(82, 102, 37, 37))
    for i in range(1, 8):
        s = m.step(scene(100 + 2 * i, 120))
        assert s.confidence == pytest.approx(min(1.0, s.psr_ratio) * min(1.0, s.colour_ratio), rel=1e-6)
        assert 0.0 < s.peak <= 1.5
    for _ in range(3):  # no target: the colour score falls far below its usual level, also while searching
        gone = m.step(room())
        assert gone.lost and min(1.0, gone.psr_ratio) * min(1.0, gone.colour_ratio) < ModelConfig().lost


def test_colour_new_to_both_histograms_is_even_odds_for_locating_but_no_evidence_for_the_target():
    img = scene(100, 120)
    cm = learn_from_box(img, Rect(82, 102, 37, 37))
    new = np.full((4, 4, 3), (200, 255, 40), np.uint8)  # a green seen neither on the ball nor round it
    assert np.allclose(cm.likelihood(new), 0.5)
    assert np.allclose(cm.seen_likelihood(new), 0.0)
    ball = img[112:128, 92:108]
    assert np.array_equal(cm.seen_likelihood(ball), cm.likelihood(ball))  # the ball's own colours: as before
    assert cm.seen_likelihood(img, (92, 112, 108, 128)).shape == (16, 16)
    # the ball's colour a little brighter, one bin up in G and R: still its colour, at half credit
    b, g, r = (30, 120, 230)
    shifted = np.full((2, 2, 3), (b, (g // 16 + 1) * 16 + 1, (r // 16 + 1) * 16 + 1), np.uint8)
    assert np.allclose(cm.seen_likelihood(shifted), 0.5 * cm.likelihood(shifted))
    assert cm.likelihood(shifted)[0, 0] == pytest.approx(0.5)  # new to both histograms


def test_an_occluder_of_colours_the_target_never_showed_is_lost_at_once():
    """A textured patch of new colours held in front of the target: its colour score is no evidence
    for the target, so the first frame it covers the target is below `lost` (as an even-odds score it
    rated about as well as a cluttered target's own)."""
    cfg = ModelConfig()
    m = TargetModel(cfg, scene(100, 120), Rect(82, 102, 37, 37))
    for i in range(1, 10):
        assert not m.step(scene(100 + i, 120)).lost
    cover = scene(110, 120)
    rng = np.random.default_rng(5)
    tex = cv2.resize(rng.integers(0, 255, (8, 8, 1), dtype=np.uint8), (48, 48), interpolation=cv2.INTER_CUBIC)
    cover[96:144, 86:134] = np.dstack([tex // 4 + 160, 255 - tex // 4, tex // 5 + 20])  # greens and cyans
    st_ = m.step(cover)
    assert st_.lost and st_.confidence < cfg.lost


def test_lost_model_does_not_relock_on_a_candidate_mostly_beyond_the_frame_edge():
    """While lost, a candidate whose box lies half outside the image is not re-locked on (its window
    there is replicated border pixels, which look-alikes match well); the same target wholly in view is."""
    cfg, m = _lost_after_following()
    for _ in range(100):  # the ball half out of the right edge (its centre 4 px inside; in reach after 69)
        st_ = m.step(scene(316, 120))
        assert st_.lost and st_.confidence < cfg.lost
    for i in range(60):
        if not m.step(scene(250, 120)).lost:
            break
    assert not m.lost and math.dist(m.centre, (250, 120)) < 4.0


def head_and_shoulders(cx: int, cy: int, frame: int, noise: list[np.ndarray]) -> np.ndarray:
    """A face (skin, two eyes and a mouth that turn a little from frame to frame) framed by dark hair,
    above a neck of the same skin and a white shirt, on the room; camera noise on top."""
    img = room()
    skin, hair = (90, 150, 220), (25, 30, 35)
    cv2.rectangle(img, (cx - 40, cy + 30), (cx + 40, cy + 110), (235, 235, 235), -1)
    cv2.ellipse(img, (cx, cy + 5), (22, 34), 0, 0, 360, hair, -1)
    cv2.rectangle(img, (cx - 11, cy + 10), (cx + 11, cy + 48), skin, -1)
    cv2.ellipse(img, (cx, cy + 2), (14, 19), 0, 0, 360, skin, -1)
    look = int(round(4 * math.sin(frame / 7.0)))
    for ex in (-6, 6):
        cv2.circle(img, (cx + ex + look, cy - 2), 2, (30, 30, 30), -1)
    cv2.line(img, (cx - 5 + look, cy + 10), (cx + 5 + look, cy + 10), (40, 40, 120), 2)
    return cv2.add(img, noise[frame % len(noise)], dtype=cv2.CV_8U)


def test_the_face_box_does_not_walk_down_onto_the_neck_of_the_same_colour():
    """The colour response (a box average of the colour likelihood) is tilted by a neighbour of the
    target's colour, here the neck below the face; a filter learnt at the merged peak took that tilt in
    as the target's look and the box walked down frame after frame (as on the real `girl` sequence:
    4-14 px low). Learnt at its own peak, the filter keeps the face's centre."""
    rng = np.random.default_rng(3)
    noise = [rng.normal(0, 8, (240, 320, 3)).astype(np.int16) for _ in range(16)]
    cx, cy = 160, 90
    box = Rect(cx - 17, cy - 30, 35, 55)  # the face and its hair; its centre is 3 px above (cx, cy)
    m = TargetModel(ModelConfig(), head_and_shoulders(cx, cy, 0, noise), box)
    low = []
    for i in range(1, 601):
        x, y = int(round(160 + 40 * math.sin(i / 15.0))), int(round(90 + 8 * math.sin(i / 9.0)))
        st_ = m.step(head_and_shoulders(x, y, i, noise))
        assert not st_.lost
        low.append(st_.centre[1] - (y - 3))
    # learnt at the merged peak: 1.3 px low over the first 100 frames, 5.6 over the last 200, 7.0 at worst;
    # at its own peak: 1.1 over the last 200, 2.7 at worst
    assert float(np.mean(low[-200:])) < 2.5 and max(low) < 4.0


def turning_head(cx: int, cy: int, turn: float, frame: int, noise: list[np.ndarray], strands: np.ndarray
                 ) -> tuple[np.ndarray, Rect]:
    """A face framed by dark hair (turn 0) that turns away (turn 1: the back of the head, all hair, its
    outline 1.8x as wide and 1.2x as tall) above a white shirt, on the room; and the outline's box."""
    img = room()
    cv2.rectangle(img, (cx - 40, cy + 26), (cx + 40, cy + 110), (235, 235, 235), -1)
    ax, ay = int(round(16 + 13 * turn)), int(round(22 + 5 * turn))
    hair = np.zeros(img.shape[:2], np.uint8)
    cv2.ellipse(hair, (cx, cy), (ax, ay), 0, 0, 360, 255, -1)
    img[hair > 0] = strands[hair > 0]
    fw = int(round(12 * (1.0 - turn)))  # the face narrows as it turns away
    if fw > 1:
        cv2.ellipse(img, (cx, cy + 2), (fw, 17), 0, 0, 360, (90, 150, 220), -1)
        look = int(round(3 * math.sin(frame / 7.0)))
        for ex in (-5, 5):
            if abs(ex) < fw:
                cv2.circle(img, (cx + ex + look, cy - 1), 2, (30, 30, 30), -1)
    return cv2.add(img, noise[frame % len(noise)], dtype=cv2.CV_8U), Rect(cx - ax, cy - ay, 2 * ax + 1, 2 * ay + 1)


def test_the_reported_box_grows_with_the_outline_of_the_targets_colours_when_the_scale_filter_does_not():
    """A head turning away (the real `girl` sequence, frames 197-239): the outline of its colours widens
    but nothing zooms, so the scale filter keeps the face's size and its box falls below IoU 0.5 with
    the outline. The colour extent sees the hair as the target's and the reported box takes
    `extent_weight` of it; the model's own scale, windows and filters are the scale filter's either way
    (the measurement is only reported, it cannot feed back into tracking)."""
    rng = np.random.default_rng(5)
    noise = [rng.normal(0, 6, (240, 320, 3)).astype(np.int16) for _ in range(16)]
    strands = np.full((240, 320, 3), 30, np.uint8)
    for _ in range(400):
        x, c = int(rng.integers(0, 320)), int(rng.integers(10, 60))
        cv2.line(strands, (x, 0), (x + int(rng.integers(-20, 20)), 240), (c, c + 5, c + 10), 1)
    runs = {}
    for weight in (0.0, ModelConfig().extent_weight):
        img, truth = turning_head(160, 100, 0.0, 0, noise, strands)
        m = TargetModel(dataclasses.replace(ModelConfig(), extent_weight=weight), img, truth)
        rows = []
        for i in range(1, 121):
            turn = min(1.0, max(0.0, (i - 30) / 30.0))
            x, y = int(round(160 + 10 * math.sin(i / 13.0))), int(round(100 + 4 * math.sin(i / 9.0)))
            img, truth = turning_head(x, y, turn, i, noise, strands)
            st_ = m.step(img)
            assert not st_.lost
            rows.append((m.box, st_.box, truth))
        runs[weight] = rows
    off, on = runs[0.0], runs[ModelConfig().extent_weight]
    assert [r[0] for r in off] == [r[0] for r in on]  # the model's own boxes: the same frame for frame
    assert all(r[1] == r[0] for r in off)  # weight 0: the scale filter's box is reported
    facing = [r[1].area / r[0].area for r in on[:30]]
    assert max(abs(v - 1.0) for v in facing) < 0.08  # the outline does not change: nor does the box
    old = float(np.mean([b.iou(t) for b, _, t in on[-30:]]))
    new = float(np.mean([b.iou(t) for _, b, t in on[-30:]]))
    grown = float(np.mean([b.area / a.area for a, b, _ in on[-30:]]))
    # the scale filter's box: IoU 0.45 with the turned head's outline; the reported one 0.50, 1.13x its area
    assert old < 0.5 and new >= old + 0.04 and grown > 1.08
