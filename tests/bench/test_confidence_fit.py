"""The offline confidence calibration (bench/confidence_fit.py, issue 11 item 4): logistic fit,
threshold choice, leave-one-sequence-out validation, and the bench's line built from them."""

import math

import numpy as np
import pytest

from bench.bench_vision import auc, learnt_confidence
from bench.confidence_fit import best_threshold, features, fit, leave_one_sequence_out


def _data(seed: int, n: int, shift: float):
    """Right frames (label 1) score higher on feature 0 than wrong ones; feature 1 is noise."""
    rng = np.random.default_rng(seed)
    y = (rng.random(n) < 0.8).astype(float)
    x = np.column_stack([rng.normal(0, 1, n) + shift * y, rng.normal(0, 1, n)])
    return x, y


def test_fit_ranks_by_the_informative_feature_and_ignores_the_noise():
    x, y = _data(1, 400, 3.0)
    m = fit(x, y)
    s = m.score(x)
    assert auc(list(s[y > 0]), list(s[y == 0])) > 0.95
    assert m.w[0] > 5 * abs(m.w[1])
    # the classes weigh the same: with 80 % right frames the scores still straddle 0.5
    assert (s[y == 0] < 0.5).mean() > 0.8 and (s[y > 0] >= 0.5).mean() > 0.8


def test_fit_refuses_a_single_class_and_mismatched_shapes():
    with pytest.raises(ValueError, match="both classes"):
        fit(np.zeros((3, 2)), np.ones(3))
    with pytest.raises(ValueError, match="expected"):
        fit(np.zeros((3, 2)), np.ones(4))


def test_best_threshold_maximises_the_balanced_accuracy():
    s = np.array([0.9, 0.8, 0.7, 0.3, 0.2, 0.75])
    y = np.array([1, 1, 1, 0, 0, 0])
    t = best_threshold(s, y)
    assert 0.3 < t <= 0.7  # every right frame kept, both low wrong frames flagged


def test_leave_one_out_scores_each_sequence_with_a_fit_that_never_saw_it():
    xa, ya = _data(2, 200, 3.0)
    xb, yb = _data(3, 200, 3.0)
    # a third sequence on which the feature means the opposite: held out, it must score badly
    xc, yc = _data(4, 200, -3.0)
    x = np.vstack([xa, xb, xc])
    y = np.concatenate([ya, yb, yc])
    g = ["a"] * 200 + ["b"] * 200 + ["c"] * 200
    lo = leave_one_sequence_out(x, y, g)
    assert lo.folds == 3 and len(lo.scores) == 600
    sc, lc = lo.scores[400:], lo.labels[400:]
    assert auc(list(sc[lc > 0]), list(sc[lc == 0])) < 0.2
    sa, la = lo.scores[:200], lo.labels[:200]
    assert auc(list(sa[la > 0]), list(sa[la == 0])) > 0.9


def test_features_are_finite_for_zero_ratios():
    v = features(0.0, 0.0, 0.5, 0.0, 0.1)
    assert len(v) == 5 and all(math.isfinite(f) for f in v)
    assert features(1.0, 1.0, 0.5, 1.0, 0.0)[:2] == [0.0, 0.0]


def test_learnt_confidence_line_reports_held_out_auc_and_shares():
    rng = np.random.default_rng(5)
    feats = []
    for name in ("s1", "s2", "s3"):
        for _ in range(60):
            ok = bool(rng.random() < 0.7)
            feats.append((name, [rng.normal(1.0 if ok else -1.0, 0.5), 0.0, rng.random(), 0.0, 0.1], ok))
    lines = learnt_confidence(feats)
    assert len(lines) == 2 and all("held-out AUC" in ln and "3 folds" in ln for ln in lines)
    assert "needs right and wrong frames" in learnt_confidence([("s1", [0.0] * 5, True)])[0]
