"""Rig control and session: configuration, calibration, the live comparison, alarms, the CLI."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hwm-rig")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
