"""Re-acquiring in worlds nobody tuned for (issue 12, randomised scenarios): sweep on past an empty
prediction, keep turning after a loss close by, and never re-acquire a still look-alike. Pure logic."""

from __future__ import annotations

import math

from behaviours.decoys import DecoyMemory
from behaviours.follow import FollowBehaviour
from behaviours.follow_config import FollowConfig
from core.types import BaseState, DriveLimits, Pose2D
from vision.types import Percept, Rect, TargetEstimate

RATE = 20.0
BASE = DriveLimits(max_v=0.6, max_w=2.0, max_accel=0.8)


def seen(x: float, y: float, tid: int = 1, label: str = "ball") -> TargetEstimate:
    """A candidate at (x, y) in the frame of a body standing at the origin facing +x."""
    return TargetEstimate(tid, Rect(100, 100, 20, 20), (110.0, 110.0), 400.0, math.atan2(y, x), 0.0,
                          math.hypot(x, y), label=label)


class Run:
    """Ticks a behaviour whose body stands still at the origin (the scripts say what the camera sees)."""

    def __init__(self, cfg: FollowConfig | None = None) -> None:
        self.b = FollowBehaviour(cfg or FollowConfig(max_v=0.3), RATE, None, BASE)
        self.t = 0.0
        self.cmd = None

    def go(self, seconds: float, where=None, also=()):
        for _ in range(int(round(seconds * RATE))):
            self.t += 1.0 / RATE
            tg = where(self.t) if callable(where) else where
            others = tuple(o(self.t) if callable(o) else o for o in also)
            targets = ((tg,) if tg else ()) + others
            p = Percept(self.t, targets=targets, followed_id=tg.id if tg else (others[0].id if others else None))
            self.cmd = self.b.step(p, BaseState(self.t, Pose2D(0.0, 0.0, 0.0)), self.t)
        return self.cmd


def crossing(t: float) -> TargetEstimate:
    """2 m ahead, walking to the robot's left at 0.5 m/s."""
    return seen(2.0, -0.5 + 0.5 * t)


def test_past_the_prediction_a_target_not_where_it_should_be_is_swept_for_toward_its_side() -> None:
    r = Run(FollowConfig(max_v=0.3, predict_time=0.5, reacquire_time=3.0, reacquire_look=0.3))
    r.go(2.0, crossing)
    r.go(1.5, None)
    assert r.b.state == "reacquire" and r.cmd.w > 0.3  # turning toward where the track's prediction ended
    # the body these scripts never turn: put the track's end straight ahead, as if the body faced it now
    b = r.b
    b.track.x, b.track.y, b.track.vx, b.track.vy = 2.0, 0.0, 0.0, 0.0
    r.go(1.0, None)
    assert r.b.state == "reacquire"
    assert "sweeping left" in r.cmd.reason  # the side it was walking to
    assert r.cmd.w > 1.1  # at the top turn rate (max_w 1.2), not stopped where nothing is


def test_without_the_sweep_an_empty_prediction_was_stared_at() -> None:
    # the same, with reacquire_look longer than the re-acquire window: the old behaviour, standing still
    r = Run(FollowConfig(max_v=0.3, predict_time=0.5, reacquire_time=3.0, reacquire_look=30.0))
    r.go(2.0, crossing)
    r.go(1.5, None)
    b = r.b
    b.track.x, b.track.y, b.track.vx, b.track.vy = 2.0, 0.0, 0.0, 0.0
    r.go(1.0, None)
    assert r.b.state == "reacquire" and "looking where the target should be" in r.cmd.reason
    assert abs(r.cmd.w) < 0.1


def test_a_target_lost_close_by_is_turned_after_past_the_prediction_horizon() -> None:
    r = Run(FollowConfig(max_v=0.3, chase_reverse=0.5, predict_time=1.0, reacquire_time=3.0))
    r.go(1.0, lambda t: seen(0.8 - 0.4 * t, -0.2 - 0.2 * t))  # coming in on the right to 0.57 m
    r.go(2.0, None)  # past the 1 s horizon
    assert r.b.state == "reacquire"
    assert "sweeping right" in r.cmd.reason and r.cmd.w < -1.0  # still turning hard the way it went


def test_a_still_target_lost_is_still_looked_for_where_it_was() -> None:
    r = Run(FollowConfig(max_v=0.3, reacquire_look=0.0))
    r.go(2.0, seen(2.0, 0.0))
    r.go(1.5, None)
    assert r.b.state == "reacquire" and "looking where the target should be" in r.cmd.reason
    assert abs(r.cmd.w) < 0.05  # it was still: it is most likely where it was (hidden), no sweep


def test_the_search_starts_on_the_side_the_target_left_the_frame_by() -> None:
    # walking right, but last seen 35 deg to the left (it left the frame there): search left first
    r = Run(FollowConfig(max_v=0.3, reacquire_time=1.0, predict_time=0.5))
    r.go(0.1, seen(2.0, 1.4))
    r.go(0.5, lambda t: seen(2.0, 1.4 - 0.2 * t))
    r.go(2.0, None)
    assert r.b.state == "search" and r.cmd.w > 0


def twin(_t: float = 0.0) -> TargetEstimate:
    return seen(1.0, 1.5, tid=7)


def test_a_still_look_alike_seen_while_the_target_moved_is_not_reacquired() -> None:
    r = Run(FollowConfig(max_v=0.3, reacquire_time=3.0))
    r.go(2.0, crossing, also=(twin,))  # the twin stands 1.8 m away at the left while the target walks
    assert r.b.decoys.decoys  # remembered
    r.go(0.6, None)
    assert r.b.state == "reacquire"
    # the target is lost; the twin is the only candidate, and attention follows it
    r.go(0.5, None, also=(twin,))
    assert r.b.state == "reacquire"
    assert 7 in r.b.declined_tracks  # handed to the perception's attention: follow something else
    r.go(0.1, seen(2.0, 0.6, tid=9))  # the real target, where it walked to
    assert r.b.state in ("centre", "follow")


def test_a_look_alike_beside_a_target_standing_still_is_not_learnt() -> None:
    # both standing still (the robot may have taken the twin): nothing is a decoy yet
    r = Run()
    r.go(2.0, seen(2.0, 0.0), also=(twin,))
    assert not r.b.decoys.decoys


def test_the_reacquire_gate_is_a_disc_round_the_last_sighting() -> None:
    # lost walking left at 0.5 m/s; 2 s later a candidate 3 m on from where it vanished: farther than
    # it could have gone (1 m + the margin), though within the old gate round the 2 s prediction
    r = Run(FollowConfig(max_v=0.3, reacquire_time=3.0, predict_time=2.0))
    r.go(2.0, crossing)
    r.go(2.0, None)
    assert r.b.state == "reacquire"
    r.go(0.1, seen(2.0, 3.5, tid=5))
    assert r.b.state == "reacquire" and 5 in r.b.declined_tracks
    r.go(0.1, seen(2.0, 1.3, tid=6))  # where it could be
    assert r.b.state in ("centre", "follow")


def test_declined_for_the_gate_only_while_the_gate_applies() -> None:
    # outside the gate while re-acquiring; once the search starts (no gate) the same track is taken
    r = Run(FollowConfig(max_v=0.3, reacquire_time=1.0, predict_time=0.5, reacquire_look=30.0))
    r.go(2.0, crossing)
    r.go(0.5, None)
    r.go(0.1, seen(2.0, 3.5, tid=5))
    assert r.b.state == "reacquire" and 5 in r.b.declined_tracks
    r.go(1.0, None)
    assert r.b.state == "search" and not r.b.declined_tracks
    r.go(0.1, seen(2.0, 3.5, tid=5))
    assert r.b.state in ("centre", "follow")


def test_decoy_memory_forgets_a_candidate_that_moves() -> None:
    m = DecoyMemory()
    for k in range(40):  # 2 s of a second walker at 0.4 m/s, 2 m away
        m.observe(3, 1.0 + 0.02 * k, 0.0, 2.0, 5.0, 5.0, 0.05 * k)
    assert not m.decoys
    for k in range(40):  # and of a twin standing still (its range noisy by a few cm)
        m.observe(4, 2.0 + 0.03 * (-1) ** k, 1.0, 2.0, 5.0, 5.0, 0.05 * k)
    assert m.near(2.1, 1.0, 1.0) and not m.near(3.0, 1.0, 1.0)


def test_a_sweep_once_begun_goes_round_once_before_the_search() -> None:
    # reacquire_time runs out mid-sweep: the sweep (1.2 rad/s) goes on round, then the search (0.62 rad/s)
    r = Run(FollowConfig(max_v=0.3, predict_time=0.5, reacquire_time=1.5, reacquire_look=0.0))
    r.go(2.0, crossing)
    b = r.b
    r.go(0.3, None)
    b.track.x, b.track.y, b.track.vx, b.track.vy = 2.0, 0.0, 0.0, 0.0  # the prediction straight ahead
    states = []
    for _ in range(int(8.0 * RATE)):
        r.go(1.0 / RATE, None)
        states.append((r.t, r.b.state, r.cmd.w))
    sweeping = [t for t, s, w in states if s == "reacquire"]
    assert sweeping[-1] > 2.0 + 4.5  # past reacquire_time, for about one turn at max_w (5.2 s)
    assert states[-1][1] == "search" and 0.5 < states[-1][2] < 0.7
