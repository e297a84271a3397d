"""`robot plot`: a recording drawn as distance, bearing, speed and state over time, with its summary."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

pytest.importorskip("matplotlib", reason="the `plot` extra (matplotlib) is not installed")
pytest.importorskip("mcap", reason="the `record` extra (mcap) is not installed")

import cv2  # noqa: E402

from robot.cli import main  # noqa: E402
from robot.plot import series  # noqa: E402


@pytest.mark.slow  # a whole run recorded, then plotted
def test_plot_of_a_recorded_run(tmp_path: Path, capsys) -> None:
    rec = tmp_path / "run.mcap"
    assert main(["run", "--duration", "2", "--no-status", "--record", str(rec)]) == 0
    capsys.readouterr()
    out = tmp_path / "run.png"
    assert main(["plot", str(rec), "--out", str(out)]) == 0
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > 500 and img.shape[1] > 800
    text = capsys.readouterr().out
    assert "40 ticks" in text and "state changes" in text
    s = series(str(rec))
    assert len(s["t"]) == 40 and s["state"][0] == "search" and s["state"][-1] in ("centre", "follow")
    seen = [(d, g) for d, g in zip(s["distance"], s["truth_distance"]) if not math.isnan(d)]
    assert seen and all(abs(d - g) < 0.3 for d, g in seen)  # what the robot saw, beside the ground truth
    assert max(s["v_cmd"]) > 0.05


def test_plot_names_a_bad_output(tmp_path: Path, capsys) -> None:
    assert main(["plot", str(tmp_path / "missing.mcap"), "--out", str(tmp_path / "x.png")]) == 2
    assert "missing.mcap" in capsys.readouterr().err
