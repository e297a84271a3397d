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


def test_separation_adds_the_share_of_wholly_hidden_frames_below_the_threshold_per_source():
    line = separation([(0.9, True), (0.2, False)], 0.3, {"rendered occlusion": [0.1, 0.2, 0.5], "coke occluded": [0.0]})
    assert "Target wholly hidden: 75.0 % of 4 frames below the threshold" in line
    assert "rendered occlusion 2/3, coke occluded 1/1" in line
    assert "Target wholly hidden: 0.0 % of 1 frames" in separation([(0.9, True)], 0.3, {"x": [0.4]})


def test_pasted_occluder_hides_the_target_frames_it_covers_and_scores_the_rest():
    import numpy as np

    from bench.bench_vision import OCCLUDER_FRAMES, Sequence, occluded_sequences
    from vision.types import Rect

    n = 60
    frames = [np.full((120, 160, 3), 40 + i, np.uint8) for i in range(n)]
    still = Sequence("still", frames, [Rect(70, 50, 20, 20)] * n, True)
    other = [np.full((120, 160, 3), 200, np.uint8)] * n  # the texture the still one's occluder gets
    moving = Sequence("moving", other, [Rect(2 * i, 50, 20, 20) for i in range(n)], True)
    a, b = occluded_sequences([still, moving])
    assert a.name == "still occluded" and a.hidden == frozenset(range(n // 2, n // 2 + OCCLUDER_FRAMES))
    assert all(a.truth[i] is None for i in a.hidden) and a.truth[n // 2 - 1] is not None
    assert a.truth[n // 2 + OCCLUDER_FRAMES] is not None
    assert not np.array_equal(a.frames[n // 2], frames[n // 2]) and a.frames[0] is frames[0]
    # a target moving 2 px a frame leaves the 1.6x box within a few frames: those are covered, not hidden
    assert 0 < len(b.hidden) < OCCLUDER_FRAMES and min(b.hidden) == n // 2
    assert all(b.truth[i] is None for i in range(n // 2, n // 2 + OCCLUDER_FRAMES))


def test_a_wrong_frame_row_says_whether_the_centre_or_the_size_is_wrong():
    from bench.bench_vision import miss_row
    from vision.types import Rect

    truth = Rect(10, 10, 20, 40)
    low = miss_row(7, Rect(10, 24, 20, 40), truth, 0.8)  # right size, 14 px too low
    assert low[:2] == (7, truth.iou(Rect(10, 24, 20, 40))) and low[1] < 0.5
    assert low[2:5] == (0.0, 14.0, 0.8) and low[5:7] == ("20x40", "20x40") and low[7] == 1.0
    small = miss_row(8, Rect(15, 20, 10, 20), truth, 0.9)  # centred, half the size
    assert small[2:4] == (0.0, 0.0) and small[7] == small[1] < 0.5
    none = miss_row(9, None, truth, 0.0)
    assert none[1] == 0.0 and none[5] == "-" and math.isnan(none[2])


def test_the_pasted_occluder_can_start_elsewhere_in_each_sequence():
    import numpy as np
    import pytest

    from bench.bench_vision import OCCLUDER_FRAMES, Sequence, occluded_sequences
    from vision.types import Rect

    n = 80
    frames = [np.full((120, 160, 3), 40 + i, np.uint8) for i in range(n)]
    still = Sequence("still", frames, [Rect(70, 50, 20, 20)] * n, True)
    other = Sequence("other", [np.full((120, 160, 3), 200, np.uint8)] * n, [Rect(70, 50, 20, 20)] * n, True)
    early = occluded_sequences([still, other], at=0.25)[0]
    assert early.hidden == frozenset(range(20, 20 + OCCLUDER_FRAMES))
    assert early.truth[19] is not None and early.truth[20] is None
    assert occluded_sequences([still, other])[0].hidden == frozenset(range(40, 40 + OCCLUDER_FRAMES))
    with pytest.raises(ValueError, match="between 0 and 1"):
        occluded_sequences([still, other], at=1.0)
