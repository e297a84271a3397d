"""`robot snapshot`: one frame from the configured camera, simulated or read through OpenCV."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import yaml

from robot.cli import main

REPO = Path(__file__).resolve().parents[2]


def test_snapshot_of_the_simulated_camera_feeds_robot_colours(tmp_path: Path, capsys) -> None:
    out = tmp_path / "frame.png"
    assert main(["snapshot", "--out", str(out)]) == 0
    img = cv2.imread(str(out))
    assert img.shape == (240, 320, 3) and img.std() > 5  # a rendered room, not a blank
    assert "320x240" in capsys.readouterr().out
    assert main(["colours", str(out), "--box", "10,10,20,20"]) == 0
    assert "space: lab" in capsys.readouterr().out


def test_snapshot_of_an_opencv_camera(tmp_path: Path) -> None:
    frames = tmp_path / "frames"
    frames.mkdir()
    pattern = np.zeros((48, 64, 3), np.uint8)
    pattern[10:20, 30:40] = (0, 0, 255)
    cv2.imwrite(str(frames / "1.png"), pattern)
    cfg = yaml.safe_load((REPO / "configs" / "sim.yaml").read_text())
    cfg["camera"] = {"type": "opencv", "source": str(frames), "width": 64, "height": 48, "fps": 10}
    cfg["sim"]["world"] = str(REPO / "worlds" / "default.yaml")
    (tmp_path / "cam.yaml").write_text(yaml.safe_dump(cfg))
    out = tmp_path / "snap.png"
    assert main(["snapshot", str(tmp_path / "cam.yaml"), "--out", str(out)]) == 0
    got = cv2.imread(str(out))
    assert got.shape == (48, 64, 3) and tuple(got[15, 35]) == (0, 0, 255) and got[0, 0].sum() == 0


def test_snapshot_refuses_a_file_name_that_is_no_image(tmp_path: Path, capsys) -> None:
    assert main(["snapshot", "--out", str(tmp_path / "frame.txt")]) == 2
    assert "--out" in capsys.readouterr().err
