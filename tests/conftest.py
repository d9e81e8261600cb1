"""Suite-wide policies: no test may leak a thread, and Qt runs offscreen."""

from __future__ import annotations

import os
import threading
from collections.abc import Iterator

import pytest
from hypothesis import settings

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

# Property tests explore the same examples on every run and machine: a failure is reproducible,
# and no timing deadline makes a shared, noisy machine fail a correct test.
settings.register_profile("hwm", derandomize=True, database=None, deadline=None)
settings.load_profile("hwm")


@pytest.fixture(autouse=True)
def no_leaked_threads() -> Iterator[None]:
    """Fail a test that leaves a thread running: a leaked acquisition or writer thread is a bug
    that would keep a real card or a file open."""
    before = set(threading.enumerate())
    yield
    leaked = [
        t
        for t in threading.enumerate()
        if t not in before and t.is_alive() and not t.name.startswith(("pydevd", "asyncio"))
    ]
    for thread in leaked:
        thread.join(timeout=2.0)
    still = [t.name for t in leaked if t.is_alive()]
    assert not still, f"test leaked threads: {still}"
