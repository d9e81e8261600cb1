"""Progress bars for long work at the command line (on stderr, so stdout stays parseable)."""

from __future__ import annotations

import sys

from tqdm import tqdm

# tqdm's monitor thread only watches for stalled bars; it outlives the bar and would keep a thread
# running after the command's work is done.
tqdm.monitor_interval = 0


def progress_bar(total: int, description: str, unit: str, *, enabled: bool = True) -> tqdm:
    """A bar on stderr; hidden when ``enabled`` is False or stderr is not a terminal."""
    return tqdm(
        total=total, desc=description, unit=unit, file=sys.stderr, disable=(not enabled) or None
    )
