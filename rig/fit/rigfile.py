"""A rig file with the fitted model: the rig file the recordings ran with, its ``[model]`` replaced
and marked as fitted (``[model.fitted]``: by whom, when, from which recordings, the parameters and
residuals, a digest of the model as written, and each drift figure's bias and scatter, which the
live drift test normalises by; docs/session.md, "Drift").

Every other table is the base rig file's, resolved and written by the project's own writer
(``rig.config.as_dict`` / ``to_toml``, the base's comments kept), so ``hwm acquire --config``
and ``hwm replay --config`` run the same rig with the fitted model; a comment at the top says
which recordings the values come from and when.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from recordings import Recording, RecordingFormatError, open_recording
from rig.config import (
    ConfigError,
    DriftNoise,
    ModelFit,
    RigConfig,
    as_dict,
    load_config,
    model_digest,
    parse_config,
    to_toml,
)
from rig.fit.data import FitInputError
from rig.fit.solver import FitResult

# The least scatter written for a drift figure, %: the live test divides by it.
MIN_SCATTER_PCT = 1e-4


@dataclass(frozen=True, slots=True)
class BaseRig:
    """The rig file a fitted one is written from, and where it came from."""

    config: RigConfig
    source: str


def base_rig_config(
    first_recording: str | os.PathLike[str], config_path: str | os.PathLike[str] | None
) -> BaseRig:
    """The rig file a fitted one is based on: ``config_path`` if given, else the one the
    recording stores (HDF5), else the bundled one. Raises FitInputError."""
    try:
        if config_path is not None:
            return BaseRig(load_config(Path(config_path)), os.fspath(config_path))
        try:
            recording = open_recording(first_recording)
        except (RecordingFormatError, ValueError, OSError) as error:
            raise FitInputError(str(error)) from None
        try:
            if isinstance(recording, Recording) and recording.metadata.config_text:
                config = parse_config(recording.metadata.config_text, recording.description)
                return BaseRig(config, f"the rig file stored in {os.fspath(first_recording)}")
        finally:
            recording.close()
        return BaseRig(load_config(), "the bundled rig file")
    except ConfigError as error:
        raise FitInputError(str(error)) from None


def fitted_rig_text(base: BaseRig, result: FitResult, files: Sequence[str], when: datetime) -> str:
    """The base rig file with the fitted values in ``[model]``, and a comment on where from."""
    model = result.fitted_model(base.config.model)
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
        f"# the other tables are those of {base.source}",
        "",
    ]
    mark = ModelFit(
        date=when.isoformat(timespec="seconds"),
        recordings=tuple(os.fspath(f) for f in files),
        parameters=result.names,
        residual_before_pct=result.residual_before_pct,
        residual_after_pct=result.residual_after_pct,
        drift={
            # the scatter the test divides by: never 0 (a noiseless simulated figure)
            name: DriftNoise(n.bias_pct, max(n.scatter_pct, MIN_SCATTER_PCT))
            for name, n in result.drift_noise.items()
            if math.isfinite(n.bias_pct) and math.isfinite(n.scatter_pct)
        },
    )
    fitted = dataclasses.replace(base.config, model=model, model_fit=mark)
    comments = base.config.text
    first = parse_config(to_toml(as_dict(fitted)), "fitted rig file")
    # The mark names the model as written (its numbers rounded as the file keeps them).
    mark = dataclasses.replace(mark, model_digest=model_digest(first.model))
    fitted = dataclasses.replace(fitted, model_fit=mark)
    text = "\n".join(lines) + to_toml(as_dict(fitted), comments_from=comments)
    parse_config(text, "fitted rig file")  # what is written is a valid rig file
    return text
