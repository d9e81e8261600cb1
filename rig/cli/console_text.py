"""What `hwm` prints can always be written, whatever the console's code page.

A Windows console redirected to a file or a pipe gets the ANSI code page (cp1252 in western
Europe), which has no θ, σ, ±, → or ≈: `hwm config check rig.toml > check.txt` crashed with
UnicodeEncodeError on its first θ. So at the entry point:

- a stream that is redirected (not a terminal) and not UTF-8 writes UTF-8: a file keeps every
  character (what Python's own UTF-8 mode does, and what Notepad and editors read);
- every stream replaces what it cannot encode instead of raising (a terminal keeps its own
  encoding: Windows' console takes Unicode itself; a name with bytes that are not UTF-8, on
  Linux, is shown with a replacement character instead of ending the command).
"""

from __future__ import annotations

import codecs
import contextlib
import io
import sys
from typing import TextIO


def _is_utf8(encoding: str | None) -> bool:
    try:
        return codecs.lookup(encoding or "").name == "utf-8"
    except LookupError:
        return False


def make_safe(stream: TextIO) -> None:
    """Reconfigure one text stream (see the module); one that cannot be is left as it is."""
    if not isinstance(stream, io.TextIOWrapper):
        return
    try:
        redirected = not stream.isatty()
    except (OSError, ValueError):
        return
    changes: dict[str, str] = {}
    if redirected and not _is_utf8(stream.encoding):
        changes["encoding"] = "utf-8"
    if stream.errors == "strict":
        changes["errors"] = "replace"
    if not changes:
        return
    with contextlib.suppress(OSError, ValueError, LookupError):
        stream.reconfigure(**changes)  # type: ignore[arg-type]


def make_output_safe() -> None:
    """Standard output and standard error, as `hwm`'s entry point leaves them."""
    for stream in (sys.stdout, sys.stderr):
        if stream is not None:
            make_safe(stream)


__all__ = ["make_output_safe", "make_safe"]
