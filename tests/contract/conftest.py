"""Fixtures: one harness per implementation, opened, and closed whatever the test did."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import DRIVE_HARNESSES, HEAD_HARNESSES  # noqa: E402


@pytest.fixture(params=sorted(DRIVE_HARNESSES))
def base(request):
    h = DRIVE_HARNESSES[request.param]().open()
    yield h
    h.close()


@pytest.fixture(params=sorted(HEAD_HARNESSES))
def head(request):
    h = HEAD_HARNESSES[request.param]().open()
    yield h
    h.close()
