"""Call events: waving (motion staying in one place) calls; walking past, blinking lights and robots do not."""

from __future__ import annotations

import math

import cv2
import numpy as np

from network.calls import WaveDetector


def frames(draw, seconds=8.0, fps=10.0):
    for k in range(int(seconds * fps)):
        img = np.full((480, 640, 3), 120, np.uint8)
        draw(img, k / fps)
        yield k / fps, img


def run(draw, robot_cell=None):
    wd = WaveDetector(640, 480, 64, wave_time=5.0)
    calls = set()
    for t, img in frames(draw):
        if robot_cell is not None:
            wd.robot_at(robot_cell, t)
        calls |= set(wd.step(img, t))
    return calls


def arm(img, t, x=300, y=200):
    a = 0.8 * math.sin(2 * math.pi * 1.5 * t)
    cv2.line(img, (x, y), (int(x + 60 * math.cos(a)), int(y + 60 * math.sin(a))), (40, 40, 40), 10)


def test_a_waving_arm_is_a_call_in_its_cell():
    calls = run(arm)
    assert calls and all(abs(c * 64 + 32 - 320) < 100 and abs(r * 64 + 32 - 200) < 100 for c, r in calls)


def test_someone_walking_past_is_not_a_call():
    assert run(lambda img, t: cv2.circle(img, (int(20 + 60 * t), 300), 16, (40, 40, 40), -1)) == set()


def test_a_blinking_light_is_not_a_call():
    assert run(lambda img, t: cv2.circle(img, (100, 100), 12, (30, 30, 250), -1) if int(t * 2) % 2 else None) == set()


def test_motion_where_a_robot_is_seen_is_not_a_call():
    assert run(arm, robot_cell=(4, 3)) == set()
