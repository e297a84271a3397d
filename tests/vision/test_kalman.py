"""Constant-velocity Kalman tracks and optimal gated assignment."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import vision.kalman as kalman
from vision.config import KalmanConfig, WindowConfig
from vision.kalman import KalmanTrack, assign, cost_matrix
from vision.types import Detection, Rect


def det(x, y, r=5, area=None):
    return Detection(box=Rect(int(x - r), int(y - r), 2 * r + 1, 2 * r + 1), centroid=(x, y),
                     area=area if area is not None else math.pi * r * r)


def brute_force(cost):
    n, m = cost.shape
    best, best_pairs = math.inf, []
    k = min(n, m)
    for rows in itertools.combinations(range(n), k):
        for cols in itertools.permutations(range(m), k):
            pairs = [(r, c) for r, c in zip(rows, cols) if np.isfinite(cost[r, c])]
            total = sum(cost[r, c] for r, c in pairs)
            # Prefer more matches, then lower cost (what assign() maximises after dropping INF).
            key = (-len(pairs), total)
            if key < (-len(best_pairs), best):
                best, best_pairs = total, pairs
    return len(best_pairs), best


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 4), st.integers(1, 4), st.data())
def test_assignment_is_optimal_and_never_uses_gated_pairs(n, m, data):
    vals = data.draw(st.lists(st.one_of(st.floats(0, 100), st.just(math.inf)), min_size=n * m, max_size=n * m))
    cost = np.array(vals).reshape(n, m)
    pairs = assign(cost)
    assert all(np.isfinite(cost[r, c]) for r, c in pairs)
    assert len({r for r, _ in pairs}) == len(pairs) == len({c for _, c in pairs})
    count, total = brute_force(cost)
    assert len(pairs) == count
    assert math.isclose(sum(cost[r, c] for r, c in pairs), total, abs_tol=1e-6)


def test_optimal_beats_greedy_nearest_first():
    # Greedy (seed 003) gives track 0 its nearest (cost 1) and leaves track 1 with 10: total 11.
    cost = np.array([[1.0, 2.0], [3.0, 10.0]])
    assert sorted(assign(cost)) == [(0, 1), (1, 0)]


def test_empty_and_all_gated():
    assert assign(np.zeros((0, 3))) == []
    assert assign(np.full((2, 2), math.inf)) == []


def track(x=100.0, y=100.0, **kw):
    return KalmanTrack(1, det(x, y), 0.0, 320, 240, WindowConfig(), KalmanConfig(**kw))


def test_velocity_converges_on_constant_motion():
    tr = track()
    for i in range(1, 20):
        t = i / 30.0
        tr.predict(t)
        tr.update(det(100 + 60 * t, 100 - 30 * t), t)
    vx, vy = tr.velocity
    assert abs(vx - 60) < 3 and abs(vy + 30) < 3
    tr.predict(20 / 30.0 + 0.5)  # coasting half a second
    assert abs(tr.centroid[0] - (100 + 60 * (20 / 30 + 0.5))) < 3


def test_gate_rejects_far_detections_and_grows_while_coasting():
    tr = track()
    for i in range(1, 10):
        tr.predict(i / 30)
        tr.update(det(100.0, 100.0), i / 30)
    tr.predict(10 / 30)
    far = det(160.0, 100.0)
    assert tr.cost(far) == math.inf
    near = det(101.0, 100.0)
    assert math.isfinite(tr.cost(near))
    d2_before = tr.mahalanobis2(det(112.0, 100.0))
    for i in range(11, 25):
        tr.predict(i / 30)
        tr.miss(i / 30)
    assert tr.mahalanobis2(det(112.0, 100.0)) < d2_before


def test_cost_matrix_shape_and_gating():
    a, b = track(50, 50), track(200, 50)
    cm = cost_matrix([a, b], [det(51, 50), det(199, 51)])
    assert cm.shape == (2, 2)
    assert np.isfinite(cm[0, 0]) and np.isfinite(cm[1, 1])
    assert cm[0, 1] == math.inf and cm[1, 0] == math.inf


def test_shift_moves_state():
    tr = track()
    tr.shift(10.0, -5.0)
    assert tr.centroid == (110.0, 95.0)


@given(st.floats(1.0, 1e5), st.floats(1.0, 1e5), st.floats(0.1, 10.0))
def test_area_cost_is_symmetric_in_scale_and_zero_only_at_equal_size(a, b, k):
    assert kalman.area_cost(a, b) == pytest.approx(kalman.area_cost(b, a))
    assert kalman.area_cost(a, a * k) == pytest.approx(kalman.area_cost(b, b * k))
    assert kalman.area_cost(a, a) == 0.0
    if abs(math.log(k)) > 1e-6:
        assert kalman.area_cost(a, a * k) > 0.0


def test_parting_twins_each_go_back_to_the_blob_of_their_own_size():
    # Two tracks at the same predicted place (they were merged): position cannot tell them apart, size can.
    small, big = track(100, 100), track(100, 100)
    small.area, big.area = 300.0, 1000.0
    near_big, near_small = det(103, 100, area=1000.0), det(97, 100, area=300.0)
    pairs = dict(assign(cost_matrix([small, big], [near_big, near_small])))
    assert pairs == {0: 1, 1: 0}


def _steady(r: int, frames: int = 20) -> KalmanTrack:
    tr = KalmanTrack(1, det(160.0, 120.0, r=r), 0.0, 320, 240, WindowConfig(), KalmanConfig())
    for i in range(1, frames):
        tr.predict(i / 20)
        tr.update(det(160.0, 120.0, r=r), i / 20)
    tr.predict(frames / 20)
    return tr


def test_gate_widens_with_the_targets_size():
    # A ball 90 px across whose centroid moves 14 px (a sixth of its size) in one frame is the same ball
    # (sim world 20 of --seed 1: gated out while plainly seen, the follower lost it at 0.6 m); the same
    # step is still too far for a 10 px ball, and a step of a whole 90 px ball's size is gated out too.
    big, small = _steady(45), _steady(5)
    assert math.isfinite(big.cost(det(174.0, 120.0, r=45)))
    assert small.cost(det(174.0, 120.0, r=5)) == math.inf
    assert big.cost(det(250.0, 120.0, r=45)) == math.inf
    # the size term is the config's: off, the big ball is gated like the small one
    off = KalmanTrack(1, det(160.0, 120.0, r=45), 0.0, 320, 240, WindowConfig(), KalmanConfig(size_noise=0.0))
    for i in range(1, 20):
        off.predict(i / 20)
        off.update(det(160.0, 120.0, r=45), i / 20)
    off.predict(1.0)
    assert off.cost(det(174.0, 120.0, r=45)) == math.inf
