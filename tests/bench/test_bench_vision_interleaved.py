"""The vision bench steps its trackers in turn on every frame (so a burst of load weighs on all alike),
and prints the wrong-frame table only when `--wrong` asks for it."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from bench.bench_vision import OpenCVStepper, Sequence, bench_sequences, rendered_sequences, run_interleaved, run_ours

if not hasattr(cv2, "TrackerMIL_create"):  # pragma: no cover - the main OpenCV package has it
    pytest.skip("needs OpenCV's MIL tracker", allow_module_level=True)


def short(n: int = 8) -> Sequence:
    return rendered_sequences(n)[0]  # "rendered moving": the ball in view throughout


class Logged:
    """A real OpenCV tracker (MIL, in the main OpenCV package) that notes which frame it was given, into a
    log shared with the others, so the order of the calls can be read back."""

    def __init__(self, name: str, log: list, seq: Sequence) -> None:
        self.name, self.log, self.seq, self.tr = name, log, seq, cv2.TrackerMIL_create()

    def init(self, frame, box) -> None:
        self.tr.init(frame, box)

    def update(self, frame):
        i = next(k for k, f in enumerate(self.seq.frames) if f is frame)
        self.log.append((i, self.name))
        return self.tr.update(frame)


def test_each_frame_goes_to_every_tracker_before_the_next_and_the_order_rotates():
    seq = short(7)
    log: list[tuple[int, str]] = []
    makers = {"A": lambda: Logged("A", log, seq), "B": lambda: Logged("B", log, seq)}
    scores = run_interleaved(seq, makers)
    assert set(scores) == {"ours", "A", "B"}
    frames = [i for i, _ in log]
    assert frames == sorted(frames) and frames == [i for i in range(1, 7) for _ in range(2)]
    # the order rotates by one a frame (ours, A, B -> A, B, ours -> B, ours, A): A and B swap on every
    # third frame
    pairs = [tuple(name for i, name in log if i == f) for f in range(1, 7)]
    assert pairs == [("A", "B"), ("B", "A"), ("A", "B"), ("A", "B"), ("B", "A"), ("A", "B")]
    assert all(len(s.times) == 6 for s in scores.values())


def test_interleaved_scores_are_those_of_each_tracker_alone():
    seq = short(10)
    cv2.setRNGSeed(7)  # MIL samples at random from OpenCV's global generator
    together = run_interleaved(seq, {"MIL": cv2.TrackerMIL_create})
    alone = run_ours(seq)
    assert (together["ours"].hits, together["ours"].total, together["ours"].lost) == (alone.hits, alone.total,
                                                                                     alone.lost)
    assert together["ours"].confidence == alone.confidence
    cv2.setRNGSeed(7)
    mil = OpenCVStepper(seq, cv2.TrackerMIL_create)
    for i in range(1, len(seq.frames)):
        mil.step(i)
    assert (together["MIL"].hits, together["MIL"].total) == (mil.score.hits, mil.score.total)


def wrong_sequence(n: int = 12) -> Sequence:
    """A rendered sequence marked real whose truth box sits far from the ball after the first frame, so
    every scored frame of ours is wrong."""
    seq = short(n)
    t0 = seq.truth[0]
    truth = [t0] + [type(t0)(2, 2, t0.w, t0.h) if t is not None else None for t in seq.truth[1:]]
    return Sequence("far truth", seq.frames, truth, True)


@pytest.mark.parametrize("flag", [False, True])
def test_the_wrong_frame_table_only_with_the_flag(capsys, flag):
    real = wrong_sequence()
    other = Sequence("plain", short(12).frames, short(12).truth, True)
    makers = {"KCF": cv2.TrackerMIL_create, "CSRT": cv2.TrackerMIL_create}
    bench_sequences([real, other], [], wrong=flag, makers=makers)
    out = capsys.readouterr().out
    assert "right (IoU >= 0.5)" in out and " wrong, " in out
    assert ("### Wrong real frames" in out) is flag
    if flag:
        assert "| far truth | 1 |" in out


def test_a_block_of_frames_per_turn_then_the_next_tracker_gets_the_same_frames():
    seq = short(8)
    log: list[tuple[int, str]] = []
    makers = {"A": lambda: Logged("A", log, seq), "B": lambda: Logged("B", log, seq)}
    scores = run_interleaved(seq, makers, block=3)
    # blocks 1-3, 4-6, 7: turns A B ours, then B ours A, then ours A B
    assert log == [(1, "A"), (2, "A"), (3, "A"), (1, "B"), (2, "B"), (3, "B"),
                   (4, "B"), (5, "B"), (6, "B"), (4, "A"), (5, "A"), (6, "A"), (7, "A"), (7, "B")]
    assert all(len(s.times) == 7 for s in scores.values())
    with pytest.raises(ValueError, match="at least 1 frame"):
        run_interleaved(seq, makers, block=0)
