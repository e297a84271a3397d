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


def pytest_collection_modifyitems(config, items) -> None:
    """Mark the tests `missing.MISSING` lists as strict xfails, with the reason."""
    from missing import MISSING

    for item in items:
        if not item.nodeid.startswith("tests/contract/"):
            continue
        params = getattr(getattr(item, "callspec", None), "params", {})
        impl = params.get("base") or params.get("head") or params.get("name")
        contract = item.path.stem.removeprefix("test_contract_")
        name = getattr(item, "originalname", item.name)
        cid = getattr(getattr(item, "callspec", None), "id", "")
        reason = MISSING.get((contract, f"{name}[{cid}]", impl)) or MISSING.get((contract, name, impl))
        if reason is not None:
            item.add_marker(pytest.mark.xfail(strict=True, reason=reason))
