"""Calibrating the followed target's confidence offline: a few features, one logistic regression,
validated by leaving one sequence out.

Why (issue 11 item 4): the model's own confidence (PSR and colour score
against their usual levels) ranks right and wrong frames only so far (AUC
about 0.75 on the development set). A learnt combination of the features the
model already computes is the cheapest next step; leaving each sequence out
in turn says what it would do on a sequence it was not fitted to, which is
the case that matters (unseen sequences are used to check). numpy only:
a few features and about a thousand frames need no library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

FEATURES = ("log PSR/usual", "log colour/usual", "merged peak", "|log scale change|", "step / size")


def features(psr_ratio: float, colour_ratio: float, peak: float, scale_change: float, step: float) -> list[float]:
    """One frame's feature vector (see FEATURES); ratios floored so a zero gives a finite log."""
    return [math.log(max(psr_ratio, 1e-3)), math.log(max(colour_ratio, 1e-3)), peak,
            abs(math.log(max(scale_change, 1e-3))), step]


@dataclass(frozen=True)
class Logistic:
    """P(right | x) = 1 / (1 + exp(-(w . z + b))), z the features standardised by the fit's mean/std."""

    w: np.ndarray
    b: float
    mean: np.ndarray
    std: np.ndarray

    def score(self, x: np.ndarray) -> np.ndarray:
        z = (np.asarray(x, np.float64) - self.mean) / self.std
        return 1.0 / (1.0 + np.exp(-(z @ self.w + self.b)))


def fit(x: np.ndarray, y: np.ndarray, l2: float = 1e-2, iters: int = 50) -> Logistic:
    """L2-regularised logistic regression by Newton's method (IRLS), classes weighted to equal total
    weight (wrong frames are a few percent: unweighted, the fit would call every frame right)."""
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    if x.ndim != 2 or len(x) != len(y) or len(x) == 0:
        raise ValueError(f"fit: expected (n, d) features and n labels, got {x.shape} and {y.shape}")
    if y.min() == y.max():
        raise ValueError("fit: both classes (right and wrong frames) are needed")
    mean = x.mean(axis=0)
    std = x.std(axis=0)
    std[std < 1e-9] = 1.0
    z = np.hstack([(x - mean) / std, np.ones((len(x), 1))])
    pos = y.sum()
    cw = np.where(y > 0, 0.5 / pos, 0.5 / (len(y) - pos))  # each class weighs half
    beta = np.zeros(z.shape[1])
    reg = np.full(z.shape[1], l2)
    reg[-1] = 0.0  # the intercept is not shrunk
    for _ in range(iters):
        p = 1.0 / (1.0 + np.exp(-(z @ beta)))
        g = z.T @ (cw * (p - y)) + reg * beta
        h = (z * (cw * p * (1.0 - p))[:, None]).T @ z + np.diag(reg)
        step = np.linalg.solve(h, g)
        beta -= step
        if np.abs(step).max() < 1e-10:
            break
    return Logistic(beta[:-1], float(beta[-1]), mean, std)


def best_threshold(scores: np.ndarray, y: np.ndarray) -> float:
    """The threshold with the largest balanced accuracy (share of right frames at or above it plus
    share of wrong frames below it)."""
    right, wrong = scores[y > 0], scores[y <= 0]
    best, best_t = -1.0, 0.5
    for t in np.unique(scores):
        v = (right >= t).mean() + (wrong < t).mean()
        if v > best:
            best, best_t = v, float(t)
    return best_t


@dataclass(frozen=True)
class LeaveOneOut:
    """Held-out scores of every frame (each from the fit without its sequence) and the shares at each
    fold's own threshold (chosen on the training sequences)."""

    scores: np.ndarray
    labels: np.ndarray
    right_kept: float  # share of right frames at or above their fold's threshold
    wrong_flagged: float  # share of wrong frames below it
    folds: int


def leave_one_sequence_out(x: np.ndarray, y: np.ndarray, groups: Sequence[str]) -> LeaveOneOut:
    """Fit on all sequences but one, score that one, for each sequence holding both classes in the rest."""
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    g = np.asarray(groups)
    scores = np.full(len(y), np.nan)
    kept = flagged = 0
    folds = 0
    for name in dict.fromkeys(groups):
        test = g == name
        train = ~test
        if y[train].min() == y[train].max():
            continue
        model = fit(x[train], y[train])
        t = best_threshold(model.score(x[train]), y[train])
        s = model.score(x[test])
        scores[test] = s
        kept += int((s[y[test] > 0] >= t).sum())
        flagged += int((s[y[test] <= 0] < t).sum())
        folds += 1
    done = ~np.isnan(scores)
    nr, nw = int((y[done] > 0).sum()), int((y[done] <= 0).sum())
    return LeaveOneOut(scores[done], y[done], kept / max(1, nr), flagged / max(1, nw), folds)
