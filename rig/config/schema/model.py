"""``[model]`` (and ``[simulated.parameters]``, and a ``--params`` file): the rig's physics.

Every key is optional: an absent one keeps the value of the model it is applied to (the paper's
rig for ``[model]``, the scaled model for ``[simulated.parameters]``).
"""

from __future__ import annotations

from pydantic import Field

from rig.config.file_schema import FileModel, PlainText, why
from rig.config.schema.common import InputFault

# The smallest friction regularisation a rig file may ask for (see docs/model.md).
MIN_STICK_VELOCITY_M_S = 1e-4
# The numbers of ``RigParameters`` a ``[model]`` table sets one to one (what it is read into and
# written from): the rest are the configuration, θD and the damper law.
MODEL_SCALARS = (
    "tub_mass_kg",
    "unbalance_mass_kg",
    "unbalance_radius_m",
    "spring_stiffness_n_m",
    "spring_angle_deg",
    "stick_velocity_m_s",
)


class DamperLawSection(FileModel):
    c0: float | None = None
    c1: float | None = Field(
        default=None, ge=0, json_schema_extra=why("a damper dissipates energy")
    )
    c2: float | None = Field(
        default=None, ge=0, json_schema_extra=why("a damper dissipates energy")
    )
    fit_limit_m_s: float | None = Field(default=None, gt=0)


class ModelSection(FileModel):
    configuration: str | None = Field(default=None, description="e.g. '1R2L'")
    theta_d_deg: float | None = Field(
        default=None, gt=0, lt=90, json_schema_extra=why("the dampers' inclination from vertical")
    )
    tub_mass_kg: float | None = Field(default=None, gt=0)
    unbalance_mass_kg: float | None = Field(default=None, ge=0)
    unbalance_radius_m: float | None = Field(
        default=None, gt=0, le=1, json_schema_extra=why("a drum radius")
    )
    spring_stiffness_n_m: float | None = Field(default=None, gt=0)
    spring_angle_deg: float | None = Field(
        default=None, gt=-90, lt=90, json_schema_extra=why("the springs' inclination from vertical")
    )
    stick_velocity_m_s: float | None = Field(
        default=None,
        ge=MIN_STICK_VELOCITY_M_S,
        json_schema_extra=why(
            "the model's step shrinks with it, and the live model would fall behind the card; "
            "docs/model.md: its figures converge by 1e-3"
        ),
    )
    damper_law: DamperLawSection | None = None

    def scalars(self) -> dict[str, float]:
        """The RigParameters numbers this table sets."""
        return {n: getattr(self, n) for n in MODEL_SCALARS if getattr(self, n) is not None}


class DriftNoiseEntry(FileModel):
    """What the fit measured of one drift figure: its mean residual against the fitted model
    and the scatter of one revolution's residual about it, both in %."""

    bias_pct: float = 0.0
    scatter_pct: float = Field(gt=0, json_schema_extra=why("the sequential test divides by it"))


class FittedSection(FileModel):
    """``[model.fitted]``: written by ``hwm fit --save``; the model above is the fitted one."""

    by: PlainText = "hwm fit"
    date: PlainText = Field(description="when it was fitted (ISO 8601)")
    recordings: list[PlainText] = Field(min_length=1)
    parameters: list[PlainText] = Field(default_factory=list)
    residual_before_pct: float | None = Field(default=None, ge=0)
    residual_after_pct: float | None = Field(default=None, ge=0)
    # A digest of the [model] it was fitted to: a [model] edited afterwards is not the fitted one.
    model_digest: PlainText = ""
    # Per drift figure ("energy", "orbit", "<damper cell>.force", "<damper cell>.phase").
    drift: dict[str, DriftNoiseEntry] = Field(default_factory=dict)


class RigModelSection(ModelSection):
    """A rig file's ``[model]``: the model's keys, and ``[model.fitted]`` once it is fitted."""

    fitted: FittedSection | None = None


class WearEntry(FileModel):
    """One ``[simulated.wear]`` entry: a factor on a damper's law (or the springs' stiffness)
    from a time on, optionally reached gradually."""

    factor: float = Field(
        gt=0, le=10, json_schema_extra=why("a factor on the law: 0.85 is 15 % weaker")
    )
    from_s: float = Field(default=0.0, ge=0, description="seconds after the run's start")
    over_s: float = Field(default=0.0, ge=0, description="seconds the change takes (0: at once)")


class SimulatedSection(FileModel):
    unbalance_radius_factor: float = Field(default=1.04, gt=0)
    damper_law_factor: float = Field(default=1.1, gt=0)
    seed: int = Field(default=0, ge=0, le=2**63 - 1)
    parameters: ModelSection | None = None
    # A channel name → what is wrong with its sensor on the simulated card (``hwm selftest``
    # finds each; daq/simulated/input_faults.py says what each puts on the input).
    wiring: dict[str, InputFault] = Field(default_factory=dict)
    # A damper cell's channel name, or "springs", to the change of its law during the run.
    wear: dict[str, WearEntry] = Field(default_factory=dict)
