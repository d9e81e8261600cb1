"""Reading the text files a user hands the rig (rig files, profiles, parameter files): one reader,
so every one of them says the same clear thing about a file that is missing, not text, or named
in a way the filesystem refuses.

Every failure is a ``TextFileError`` whose message starts with the file's name; callers turn it
into their own layer's error (a rig file's ``ConfigError``, a profile's ``ProfileError``).
"""

from __future__ import annotations

import errno
import reprlib
import tomllib
from pathlib import Path
from typing import Any

from rig.output_files import special_file

# The largest text file the rig reads: a rig file or a profile is a few kB; anything this large
# is the wrong file (a recording given by mistake) and is refused before it fills memory.
MAX_TEXT_BYTES = 16 * 1024 * 1024


class TextFileError(ValueError):
    """A text file that cannot be read or parsed; the message names the file and the reason."""


def refuse_special_file(path: Path | str, what: str = "file") -> None:
    """A TextFileError when ``path`` is a named pipe, a device node or a socket: every command
    refuses one at once, before reading it (reading one blocks: a named pipe waits for a writer,
    a terminal for a line; or never ends: /dev/zero, /dev/urandom)."""
    kind = special_file(path)
    if kind is not None:
        raise TextFileError(f"{_short(str(path))} is {kind}, not a {what}")


def read_text(path: Path | str, what: str = "file") -> str:
    """The file's text, decoded as UTF-8 (a byte-order mark is allowed and dropped).

    ``what`` names the kind of file in the "no such ..." message ("rig file", "profile")."""
    name = str(path)
    if "\x00" in name:
        raise TextFileError(f"{name!r}: a file name cannot contain a NUL character")
    file = Path(path)
    refuse_special_file(file, what)
    try:
        with file.open("rb") as stream:
            data = stream.read(MAX_TEXT_BYTES + 1)
    except FileNotFoundError:
        raise TextFileError(f"{name}: no such {what}") from None
    except IsADirectoryError:
        raise TextFileError(f"{name}: is a folder, not a {what}") from None
    except OSError as error:
        if error.errno == errno.ENAMETOOLONG:
            raise TextFileError(
                f"{_short(name)}: the file name is too long for the filesystem"
            ) from None
        raise TextFileError(f"{name}: cannot read it ({error.strerror or error})") from None
    if len(data) > MAX_TEXT_BYTES:
        raise TextFileError(
            f"{name}: larger than {MAX_TEXT_BYTES // (1024 * 1024)} MiB; not a {what}"
        )
    return decode(data, name)


def decode(data: bytes, name: str) -> str:
    """UTF-8 text, or a TextFileError saying where the first byte that is not UTF-8 is."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        offset = error.start + (3 if data.startswith(b"\xef\xbb\xbf") else 0)
        raise TextFileError(
            f"{name} is not UTF-8 text (byte 0x{data[offset]:02x} at offset {offset})"
        ) from None


def parse_toml(text: str, name: str) -> dict[str, Any]:
    """The TOML document, or a TextFileError naming ``name`` (also for absurd nesting)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise TextFileError(f"{name}: not valid TOML ({error})") from None
    except RecursionError:
        raise TextFileError(f"{name}: not valid TOML (nested too deeply)") from None


def read_toml(path: Path | str, what: str = "file") -> dict[str, Any]:
    return parse_toml(read_text(path, what), str(path))


_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60
_REPR.maxlevel = 3
_REPR.maxlist = 6
_REPR.maxdict = 4


def _short(name: str) -> str:
    return name if len(name) <= 80 else f"{name[:40]}…{name[-30:]}"


def short_repr(value: Any) -> str:
    """A value as a message shows it: Python's repr, cut short for long or deep values."""
    return _REPR.repr(value)
