"""A rig file with the fitted model: the rig file the recordings ran with, its ``[model]`` replaced.

Every other table is the base rig file's, resolved and written by the project's own writer
(``rig.config.as_dict`` / ``to_toml``), so ``hwm acquire --config`` and ``hwm replay --config``
run the same rig with the fitted model; a comment at the top says which recordings the values
come from and when.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path

from recordings import Recording, RecordingFormatError, open_recording
from rig.config import ConfigError, RigConfig, as_dict, load_config, parse_config, to_toml
from rig.fit.data import FitInputError
from rig.fit.solver import FitResult


def base_rig_config(
    first_recording: str | os.PathLike[str], config_path: str | os.PathLike[str] | None
) -> RigConfig:
    """The rig file a fitted one is based on: ``config_path`` if given, else the one the
    recording stores (HDF5), else the bundled one. Raises FitInputError."""
    try:
        if config_path is not None:
            return load_config(Path(config_path))
        try:
            recording = open_recording(first_recording)
        except (RecordingFormatError, ValueError, OSError) as error:
            raise FitInputError(str(error)) from None
        try:
            if isinstance(recording, Recording) and recording.metadata.config_text:
                return parse_config(recording.metadata.config_text, recording.description)
        finally:
            recording.close()
        return load_config()
    except ConfigError as error:
        raise FitInputError(str(error)) from None


def fitted_rig_text(
    base: RigConfig, result: FitResult, files: Sequence[str], when: datetime
) -> str:
    """The base rig file with the fitted values in ``[model]``, and a comment on where from."""
    model = result.fitted_model(base.model)
    values = ", ".join(
        f"{p.name} = {p.value:.6g} ± {p.uncertainty:.2g}"
        if p.uncertainty is not None
        else f"{p.name} = {p.value:.6g}"
        for p in result.parameters
    )
    lines = [
        f"# hwm-rig rig file: [model] fitted by `hwm fit` on {when.isoformat(timespec='seconds')}",
        f"# from {', '.join(os.fspath(f) for f in files)}",
        f"# fitted: {values}",
        f"# (damper_law_scale multiplies C0, C1 and C2; {result.message})",
        f"# the other tables are those of {base.source_path or 'the base rig file'}",
        "",
    ]
    text = "\n".join(lines) + to_toml(as_dict(dataclasses.replace(base, model=model)))
    parse_config(text, "fitted rig file")  # what is written is a valid rig file
    return text
