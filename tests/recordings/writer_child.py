"""A writer in its own process, for the crash tests: ``python writer_child.py MODE PATH``.

MODE ``kill``: write forever, printing ``flushed N`` after each explicit flush, until the parent
kills it. MODE ``ebadf``: after a few flushes the recording's file descriptor is swapped for a
read-only one, so HDF5's own writes fail as on a dying disk; the child prints ``error: ...``
when the writer reports it, closes, and must exit normally (HDF5 must not crash at exit).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from recordings import RecorderError, RecordingWriter
from tests.recordings.support import RATE, block, channels, metadata

BLOCK = 500


def _break_descriptor(path: str) -> None:
    target = os.path.realpath(path)
    for name in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{name}") == target:
                read_only = os.open(target, os.O_RDONLY)
                os.dup2(read_only, int(name))
                os.close(read_only)
        except OSError:
            continue


def main(mode: str, path: str) -> int:
    writer = RecordingWriter(path, channels(), RATE, metadata(), queue_blocks=64)
    writer.start()
    try:
        for k in range(20_000):
            writer.submit(block(k * BLOCK, BLOCK), timeout_s=10.0)
            if k % 4 == 3:
                print(f"flushed {writer.flush()}", flush=True)
            if mode == "ebadf" and k == 11:
                _break_descriptor(path)
    except RecorderError as error:
        print(f"error: {error}", flush=True)
    finally:
        writer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
