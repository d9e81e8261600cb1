"""``[model]`` (and ``[simulated.parameters]``, and a ``--params`` file): the rig's physics.

Every key is optional: an absent one keeps the value of the model it is applied to (the paper's
rig for ``[model]``, the scaled model for ``[simulated.parameters]``).
"""

from __future__ import annotations

from pydantic import Field

from rig.config.file_schema import FileModel, why

# The smallest friction regularisation a rig file may ask for (see docs/model.md).
MIN_STICK_VELOCITY_M_S = 1e-4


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
        names = (
            "tub_mass_kg",
            "unbalance_mass_kg",
            "unbalance_radius_m",
            "spring_stiffness_n_m",
            "spring_angle_deg",
            "stick_velocity_m_s",
        )
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}


class SimulatedSection(FileModel):
    unbalance_radius_factor: float = Field(default=1.04, gt=0)
    damper_law_factor: float = Field(default=1.1, gt=0)
    seed: int = Field(default=0, ge=0, le=2**63 - 1)
    parameters: ModelSection | None = None
