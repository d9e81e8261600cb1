"""What every `hwm` sub-command shares: the user-error type and output helpers."""

from __future__ import annotations

import json
import math
import sys
from typing import Any


class CommandError(Exception):
    """A user mistake or an expected failure: reported as one clear line and exit code 2.

    Command modules convert their layer's own errors (bad parameter, bad file, bad configuration)
    into this, so the user never sees a traceback for something they can fix.
    """

    def __init__(self, message: str, exit_code: int = 2) -> None:
        super().__init__(message)
        self.message = message
        self.exit_code = exit_code


def _json_safe(value: Any) -> Any:
    """Replace non-finite floats by None: strict JSON has no NaN or Infinity."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if hasattr(value, "item") and callable(value.item):  # numpy scalars
        return _json_safe(value.item())
    return value


def print_json(obj: Any) -> None:
    """Print one JSON object on stdout, strict (no NaN), for scripts that parse it."""
    sys.stdout.write(json.dumps(_json_safe(obj), indent=2, allow_nan=False) + "\n")
    sys.stdout.flush()
