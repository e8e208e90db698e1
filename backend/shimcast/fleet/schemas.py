"""Request and response bodies of the fleet domain (heads, axes, drives)."""

from datetime import datetime
from typing import Annotated, Literal

from pydantic import Field, StringConstraints, field_validator

from shimcast.schemas import FiniteFloat, OutModel, StrictModel

AxisName = Literal["A", "C"]
ShimModelName = Literal["axial_pitch", "lead_angle"]
Serial = Annotated[str, StringConstraints(pattern=r"^[A-Za-z0-9._-]{1,64}$")]
LengthMm = Annotated[FiniteFloat, Field(gt=0, le=10_000)]
"""Worm and wheel dimensions: a drive larger than 10 m is a unit error."""


class DriveIn(StrictModel):
    """Worm-drive parameters; every field optional, defaults are the seed article's values."""

    lead_mm: LengthMm | None = None
    pitch_diameter_mm: LengthMm | None = None
    wheel_pitch_radius_mm: LengthMm | None = None
    pressure_angle_deg: Annotated[FiniteFloat, Field(gt=0, lt=45)] | None = None
    worm_starts: Annotated[int, Field(ge=1, le=12)] | None = None
    wheel_teeth: Annotated[int, Field(ge=1, le=1000)] | None = None
    friction_coefficient: Annotated[FiniteFloat, Field(gt=0, le=1)] | None = None
    backlash_limit_deg: Annotated[FiniteFloat, Field(gt=0, lt=1)] | None = None
    shim_thickness_mm: Annotated[FiniteFloat, Field(ge=0, le=100)] | None = None
    shim_step_mm: Annotated[FiniteFloat, Field(gt=0, le=1)] | None = None
    clamping_force_capacity_n: Annotated[FiniteFloat, Field(gt=0, le=1e9)] | None = None
    rated_torque_nm: Annotated[FiniteFloat, Field(gt=0, le=1e7)] | None = None
    worm_length_mm: LengthMm | None = None
    thermal_expansion_per_k: Annotated[FiniteFloat, Field(gt=0, lt=1e-3)] | None = None
    shim_model: ShimModelName | None = None


class DriveOut(OutModel):
    lead_mm: float
    pitch_diameter_mm: float
    wheel_pitch_radius_mm: float
    wheel_pitch_radius_is_default: bool
    pressure_angle_deg: float
    worm_starts: int
    wheel_teeth: int
    friction_coefficient: float
    backlash_limit_deg: float
    shim_thickness_mm: float
    shim_step_mm: float
    clamping_force_capacity_n: float
    rated_torque_nm: float
    worm_length_mm: float
    thermal_expansion_per_k: float
    shim_model: ShimModelName
    lead_angle_deg: float
    reduction_ratio: float
    default_fields: list[str] = Field(
        default_factory=list,
        description="Fields left at the server default (not given, or given as the default value).",
    )


class HeadCreate(StrictModel):
    serial: Serial
    name: Annotated[str, StringConstraints(max_length=200)] = ""
    machine: Annotated[str, StringConstraints(max_length=200)] = ""
    site: Annotated[str, StringConstraints(max_length=200)] = ""
    axes: dict[AxisName, DriveIn] | None = None

    @field_validator("serial")
    @classmethod
    def _not_only_dots(cls, serial: str) -> str:
        if set(serial) == {"."}:
            raise ValueError("a serial cannot consist of dots only")
        return serial

    @field_validator("axes")
    @classmethod
    def _at_least_one_axis(cls, axes: dict | None) -> dict | None:
        if axes is not None and not axes:
            raise ValueError("give at least one axis, or leave axes out for A and C")
        return axes


class HeadPatch(StrictModel):
    name: Annotated[str, StringConstraints(max_length=200)] | None = None
    machine: Annotated[str, StringConstraints(max_length=200)] | None = None
    site: Annotated[str, StringConstraints(max_length=200)] | None = None


AxisStatus = Literal["unknown", "ok", "plan", "due", "overdue"]


class AxisSummary(OutModel):
    name: str
    status: AxisStatus
    backlash_deg: float | None
    backlash_sigma_deg: float | None = None
    limit_deg: float
    growth_deg_per_day: float | None
    due_p10: datetime | None
    due_p50: datetime | None
    due_p90: datetime | None
    due_reason: str | None = None
    open_alerts: int
    last_measured_at: datetime | None
    stale: bool = False
    wheel_pitch_radius_mm: float | None = None


class HeadOut(OutModel):
    serial: str
    name: str
    machine: str
    site: str
    status: AxisStatus
    stale: bool = False
    axes: list[AxisSummary]


class AxisOut(AxisSummary):
    serial: str
    n_readings: int
    drive: DriveOut
