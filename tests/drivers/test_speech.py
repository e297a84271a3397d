"""Speakers: espeak-ng runs as a child process and never blocks; the log speaker keeps what was said."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from core.errors import DeviceClosed, DeviceError
from drivers.speech import EspeakSpeaker, LogSpeaker


def test_log_speaker_keeps_phrases() -> None:
    with LogSpeaker() as s:
        s.say("Where are you?")
        s.play("error")
    assert s.said == ["Where are you?", "error"]


def test_espeak_runs_the_program_with_voice_and_rate(tmp_path: Path) -> None:
    out = tmp_path / "args.txt"
    exe = tmp_path / "espeak-ng"
    exe.write_text(f"#!/bin/sh\necho \"$@\" > {out}\n")
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    sp = EspeakSpeaker(voice="en-gb", words_per_minute=140, exe=str(exe))
    with sp:
        sp.say("Following you.")
        sp._proc.wait(timeout=10)
    assert out.read_text().strip() == "-v en-gb -s 140 Following you."
    with pytest.raises(DeviceClosed):
        sp.say("again")


def test_missing_espeak_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("PATH", "/nonexistent")
    sp = EspeakSpeaker()
    with pytest.raises(DeviceError, match="apt-get install espeak-ng"):
        sp.open()
    assert os.environ["PATH"] == "/nonexistent"
