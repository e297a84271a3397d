"""Speakers on the computer itself: espeak-ng where it is installed, or the log.

Seed 002's robot speaks prompts ("Where are you?"). A base with its own
sounds (Kobuki) is its own Speaker; otherwise the computer speaks. Saying
never blocks the loop: espeak-ng runs as a child process, and a new phrase
replaces one still being spoken.
"""

from __future__ import annotations

import logging
import shutil
import subprocess

from drivers.interfaces import Speaker
from core.types import DeviceInfo

log = logging.getLogger(__name__)


class LogSpeaker(Speaker):
    """Writes phrases to the log (and keeps them), for simulation and robots without a voice."""

    name = "speaker (log)"

    def __init__(self, name: str | None = None) -> None:
        super().__init__(name)
        self.said: list[str] = []

    def say(self, phrase: str) -> None:
        self.said.append(phrase)
        log.info("say: %s", phrase)

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(kind="speaker", model="log")


class EspeakSpeaker(Speaker):
    """Speaks through espeak-ng (Debian/Ubuntu: apt-get install espeak-ng)."""

    name = "speaker (espeak-ng)"

    def __init__(self, voice: str = "en", words_per_minute: int = 160, exe: str | None = None,
                 name: str | None = None) -> None:
        super().__init__(name)
        self.voice = voice
        self.wpm = words_per_minute
        self.exe = exe or shutil.which("espeak-ng") or shutil.which("espeak")
        self._proc: subprocess.Popen | None = None
        self.said: list[str] = []

    @classmethod
    def available(cls) -> bool:
        return bool(shutil.which("espeak-ng") or shutil.which("espeak"))

    def _open(self) -> None:
        if self.exe is None:
            from core.errors import DeviceError
            raise DeviceError(f"{self.name}: espeak-ng is not installed (apt-get install espeak-ng), "
                              "or set speaker.type: log")

    def say(self, phrase: str) -> None:
        self._check_not_closed()
        self.said.append(phrase)
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()  # the newest phrase matters, not a queue of old ones
        try:
            self._proc = subprocess.Popen([self.exe, "-v", self.voice, "-s", str(self.wpm), phrase],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except OSError as exc:
            log.warning("%s: could not start %s (%s)", self.name, self.exe, exc)

    def _close(self) -> None:
        if self._proc is not None and self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(timeout=1.0)
            except subprocess.TimeoutExpired:
                self._proc.kill()

    @property
    def info(self) -> DeviceInfo:
        return DeviceInfo(kind="speaker", model="espeak-ng", details={"voice": self.voice})
