"""What a test may rely on of the platform it runs on (the lab PC is Windows)."""

from __future__ import annotations

import signal
import sys

import pytest

WINDOWS = sys.platform == "win32"

# The return code of a child ended by ``Popen.kill()``: SIGKILL on POSIX, TerminateProcess with
# exit code 1 on Windows. Either way it gets no chance to close its files.
KILLED = 1 if WINDOWS else -signal.SIGKILL


def posix_only(why: str) -> pytest.MarkDecorator:
    """Skip a test on Windows, saying which POSIX feature it needs."""
    return pytest.mark.skipif(WINDOWS, reason=f"POSIX only: {why}")


__all__ = ["KILLED", "WINDOWS", "posix_only"]
