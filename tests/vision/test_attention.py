"""Attention between candidate trackers: criteria, persistence interval, hysteresis, motion."""

import pytest

from vision.attention import Attention
from vision.config import AttentionConfig, TargetConfig, WindowConfig
from vision.predictive import PredictiveTracker
from vision.types import Detection, Rect


def tr(i, x, y, area, t=0.0, score=1.0):
    r = int((area / 3.14) ** 0.5)
    d = Detection(box=Rect(int(x - r), int(y - r), 2 * r + 1, 2 * r + 1), centroid=(x, y), area=area, score=score)
    return PredictiveTracker(i, d, t, 320, 240, WindowConfig())


def att(criterion="largest", persistence=0.0, **kw):
    return Attention(AttentionConfig(criterion=criterion, persistence=persistence), TargetConfig(**kw))


def test_persistence_interval_holds_back_a_new_candidate():
    a = att(persistence=0.3)
    t = tr(1, 50, 50, 100, t=1.0)
    assert a.choose([t], 1.1) is None
    assert a.choose([t], 1.3) == 1


@pytest.mark.parametrize("criterion,expected", [("largest", 2), ("persistent", 1), ("colour", 3)])
def test_criteria(criterion, expected):
    a = att(criterion)
    tracks = [tr(1, 50, 50, 100, t=-2.0, score=0.5), tr(2, 200, 50, 400, score=0.5), tr(3, 100, 100, 50, score=0.9)]
    tracks[0].hits = 50
    assert a.choose(tracks, 0.0) == expected


def test_closest_keeps_the_followed_target_and_then_the_nearest_to_where_it_was():
    a = att("closest")
    a1, a2 = tr(1, 50, 50, 100), tr(2, 200, 50, 900)
    assert a.choose([a1, a2], 0.0) == 2  # nothing followed yet: the larger
    assert a.choose([a1, a2], 0.1) == 2
    a3 = tr(3, 190, 60, 100)
    assert a.choose([a1, a3], 0.2) == 3  # 2 is gone: the one nearest where it was


def test_hysteresis_needs_a_clear_win_to_switch():
    a = att("largest")
    a1, a2 = tr(1, 50, 50, 400), tr(2, 200, 50, 300)
    assert a.choose([a1, a2], 0.0) == 1
    a2.area = 500.0  # bigger, but not by switch_margin (1.5)
    assert a.choose([a1, a2], 0.1) == 1
    a2.area = 700.0
    assert a.choose([a1, a2], 0.2) == 2


def test_moving_target_definition_ignores_still_blobs():
    a = att("largest", moving="moving", min_speed=20.0)
    still, moving = tr(1, 50, 50, 900), tr(2, 200, 50, 100)
    moving.update(Detection(box=Rect(205, 45, 11, 11), centroid=(210.0, 50.0), area=100.0), 0.1)
    still.update(Detection(box=Rect(45, 45, 11, 11), centroid=(50.0, 50.0), area=900.0), 0.1)
    assert a.choose([still, moving], 0.1) == 2


def test_no_candidates_drops_the_followed():
    a = att()
    assert a.choose([tr(1, 5, 5, 100)], 0.0) == 1
    assert a.choose([], 0.1) is None and a.followed is None


@pytest.mark.parametrize("criterion", ["largest", "closest", "persistent", "colour"])
def test_followed_target_hidden_in_a_merged_blob_is_never_swapped(criterion):
    # A nearer twin in front is bigger, scores better and is trusted: while the followed track is
    # occluded (coasting inside the twin's blob) attention stays on it whatever the criterion.
    a = att(criterion)
    ball = tr(1, 100, 100, 300, t=-1.0, score=0.8)
    ball.hits = 40
    assert a.choose([ball], 0.0) == 1
    twin = tr(2, 110, 130, 3000, t=-1.0, score=1.0)
    twin.hits = 100
    ball.search.occluded(ball.box)
    assert a.choose([ball, twin], 0.1) == 1
    ball.search.found(ball.box)
    if criterion != "closest":
        assert a.choose([ball, twin], 0.2) == 2  # seen again on its own: the criterion decides as before


def test_a_declined_track_is_never_chosen_even_while_followed():
    # the consumer (the follow behaviour) found track 2 a still look-alike: the other candidate is
    # followed, though smaller; and alone, the declined one is not followed at all
    a = att("largest")
    t1, t2 = tr(1, 50, 50, 100), tr(2, 200, 50, 900)
    assert a.choose([t1, t2], 0.0) == 2
    a.declined = frozenset({2})
    assert a.choose([t1, t2], 0.1) == 1
    assert a.choose([t2], 0.2) is None
