"""`robot replay`: the same code on a recording makes the same decisions; a changed parameter shows where it differs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

pytest.importorskip("mcap", reason="the `record` extra (mcap) is not installed")

from robot.cli import main  # noqa: E402


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("replay") / "run.mcap"
    assert main(["run", "--duration", "3", "--no-status", "--record", str(out)]) == 0
    return out


@pytest.mark.slow  # a whole run recorded, then replayed
def test_replay_of_an_unchanged_robot_matches_every_tick(recording: Path, tmp_path: Path, capsys) -> None:
    js = tmp_path / "replay.json"
    assert main(["replay", str(recording), "--summary-json", str(js)]) == 0
    s = json.loads(js.read_text())
    assert s["same"] and s["first_difference"] is None and s["differing_ticks"] == 0
    assert s["ticks_compared"] == s["ticks_recorded"] == 60 and s["frames"] > 0
    assert [c["to"] for c in s["state_changes"]][:1] == ["centre"]
    assert "identical on every tick" in capsys.readouterr().out


@pytest.mark.slow  # a whole run recorded, then replayed
def test_a_changed_behaviour_parameter_reports_the_first_differing_tick(recording: Path, tmp_path: Path,
                                                                        capsys) -> None:
    js = tmp_path / "replay.json"
    assert main(["replay", str(recording), "--set", "behaviour.distance=1.6", "--summary-json", str(js)]) == 1
    s = json.loads(js.read_text())
    d = s["first_difference"]
    assert not s["same"] and d is not None and s["differing_ticks"] >= 1
    assert d["recorded"]["command"]["v"] != d["replayed"]["command"]["v"]
    assert d["tick"] > 0  # the search before the target is seen does not depend on the follow distance
    text = capsys.readouterr().out
    assert f"first at tick {d['tick']}" in text and "recorded:" in text and "replayed:" in text


def test_replay_names_a_file_that_is_not_a_recording(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "x.mcap"
    bad.write_text("hello")
    assert main(["replay", str(bad)]) == 2
    assert str(bad) in capsys.readouterr().err


@pytest.mark.slow  # a whole run recorded, then replayed
def test_an_rgbd_robot_replays_exactly_with_its_recorded_depth(tmp_path: Path) -> None:
    """The Kobuki ranges its target from the depth image: replay needs the depth, bit for bit."""
    rec = tmp_path / "kobuki.mcap"
    config = str(Path(__file__).resolve().parents[2] / "configs" / "kobuki.yaml")
    assert main(["run", config, "--set", "fake=true", "--duration", "1.5", "--no-status", "--record", str(rec)]) == 0
    js = tmp_path / "replay.json"
    assert main(["replay", str(rec), "--summary-json", str(js)]) == 0
    s = json.loads(js.read_text())
    assert s["same"] and s["ticks_compared"] == s["ticks_recorded"] > 0
    from robot.mcap_read import decode_depth, read_recording

    depth = decode_depth(read_recording(rec, {"/camera/depth"}).messages[0].data)
    assert depth.dtype.name == "float32" and depth.shape == (240, 424) and depth.max() > 0


@pytest.mark.slow  # a whole run recorded, then replayed on the page
def test_replay_on_the_operator_page(recording: Path, tmp_path: Path) -> None:
    pytest.importorskip("aiohttp", reason="the `view` extra (aiohttp) is not installed")
    import re
    import subprocess
    import sys
    import time
    import urllib.request

    exe = Path(sys.executable).with_name("robot")
    proc = subprocess.Popen([str(exe), "replay", str(recording), "--view", "127.0.0.1:0"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        line = proc.stderr.readline()
        url = re.search(r"operator page: (\S+)", line).group(1)
        states = []
        while proc.poll() is None and len(states) < 5:
            try:
                with urllib.request.urlopen(url + "api/state", timeout=2) as r:
                    s = json.loads(r.read())
                if s.get("now") is not None:
                    states.append(s["now"])
                    with urllib.request.urlopen(url + "frame.jpg", timeout=2) as r:
                        assert r.read()[:2] == b"\xff\xd8"
            except OSError:
                pass
            time.sleep(0.2)  # polling a subprocess, not timing it
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and "identical on every tick" in out
    assert len(states) >= 2 and states == sorted(states) and states[-1] > states[0]  # paced: the page saw it go by
