"""The vision bench's confidence separation figures (issue 11 item 4): AUC and threshold shares."""

import math

from bench.bench_vision import auc, separation


def test_auc_is_the_share_of_right_wrong_pairs_ordered_with_ties_half():
    assert auc([0.9, 0.8, 0.7], [0.1, 0.2]) == 1.0
    assert auc([0.1], [0.9]) == 0.0
    assert auc([0.5, 0.5], [0.5]) == 0.5
    # 2 right x 2 wrong: (0.9 > both), (0.4 > 0.3, < 0.6): 3 of 4 pairs
    assert auc([0.9, 0.4], [0.6, 0.3]) == 0.75
    assert math.isnan(auc([], [0.3]))


def test_separation_reports_the_shares_at_the_threshold_and_the_best_one():
    line = separation([(0.9, True), (0.8, True), (0.2, False), (0.85, False)], 0.3)
    assert "AUC 0.750" in line
    assert "100.0 % of right frames above it, 50.0 % of wrong frames below it" in line
    assert "no AUC" in separation([(0.9, True)], 0.3)
