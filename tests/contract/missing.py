"""Contract tests that still fail for an implementation because a named piece of issue 9 has not landed.

Each becomes `xfail(strict=True)` (conftest.py): the day the piece lands the test passes, the strict
xfail turns that into a failure, and its line here must go. Never a weaker assertion instead.
"""

from __future__ import annotations

# (contract file, test function, implementation) -> what is missing
MISSING: dict[tuple[str, str, str], str] = {
}
