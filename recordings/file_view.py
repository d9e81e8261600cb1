"""A file seen at a length of our choosing, for readers that trust a file's own length.

HDF5 opens a cut recording only at the length its header promises (so the view pads it with
zeros, which checksums then refuse); npTDMS reads to the end of a file (so the view stops it at
the last whole segment). One view serves both: the file's bytes up to ``length``, zeros past
its real end.
"""

from __future__ import annotations

import io
from typing import IO, Any


class FixedLengthView(io.RawIOBase):
    """``stream`` seen as exactly ``length`` bytes long. ``owns_stream``: close it with the view."""

    def __init__(self, stream: IO[bytes], length: int, *, owns_stream: bool = False) -> None:
        self._stream = stream
        self._real = stream.seek(0, io.SEEK_END)
        self._length = length
        self._owns = owns_stream
        self._pos = 0

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        base = {io.SEEK_SET: 0, io.SEEK_CUR: self._pos, io.SEEK_END: self._length}[whence]
        self._pos = max(0, base + offset)
        return self._pos

    def tell(self) -> int:
        return self._pos

    def readinto(self, buffer: Any) -> int:
        view = memoryview(buffer).cast("B")
        want = max(0, min(len(view), self._length - self._pos))
        got = 0
        if want and self._pos < self._real:
            self._stream.seek(self._pos)
            got = self._stream.readinto(view[: min(want, self._real - self._pos)]) or 0  # type: ignore[attr-defined]
        view[got:want] = bytes(want - got)
        self._pos += want
        return want

    def close(self) -> None:
        if self._owns:
            self._stream.close()
        super().close()
