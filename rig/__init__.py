"""Rig control and session: configuration, calibration, the live comparison, alarms, the CLI."""

# The one place the version is written: pyproject.toml reads it from here (setuptools' dynamic
# version), so `hwm --version` needs no package metadata lookup.
__version__ = "0.1.0"

__all__ = ["__version__"]
