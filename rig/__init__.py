"""Rig control and session: configuration, calibration, the live comparison, alarms, the CLI."""

from __future__ import annotations

from typing import Any


def _installed_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("hwm-rig")
    except PackageNotFoundError:  # running from a source tree that was not installed
        return "0.0.0+unknown"


def __getattr__(name: str) -> Any:
    # Looked up on first use: importlib.metadata costs more than the whole of `hwm --help`.
    if name == "__version__":
        return _installed_version()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["__version__"]  # provided by __getattr__
