"""Response bodies of the estimates domain."""

from datetime import datetime

from pydantic import BaseModel, Field

from shimcast.fleet.schemas import AxisStatus


class DueDates(BaseModel):
    p10: datetime | None
    p50: datetime | None
    p90: datetime | None


class ForecastOut(BaseModel):
    as_of: datetime
    backlash_deg: float | None
    backlash_sigma_deg: float | None
    growth_deg_per_day: float | None
    growth_sigma_deg_per_day: float | None
    limit_deg: float
    status: AxisStatus
    due: DueDates | None
    due_reason: str | None = None
    thermal_deg_per_k: float | None = None
    n_readings: int


class ShimOut(BaseModel):
    backlash_deg: float
    backlash_sigma_deg: float
    target_residual_deg: float
    remove_deg: float
    remove_conservative_deg: float
    model: str
    lead_angle_deg: float
    backlash_linear_mm: float
    shim_delta_mm: float
    shim_delta_conservative_mm: float
    shim_now_mm: float
    shim_new_mm: float
    shim_new_conservative_mm: float
    shim_change_mm: float = Field(
        description="shim_new_mm − shim_now_mm, the sign of adjustments: negative = thinner shim"
    )
    shim_change_conservative_mm: float
    step_mm: float
    tangential_force_n: float
    axial_force_n: float
    clamping_force_required_n: float
    clamping_force_capacity_n: float
    clamping_ok: bool
    learned_mm_per_deg: float | None = None
    learned_sigma_mm_per_deg: float | None = None
    learned_n: int | None = None
    sensitivity_source: str
    model_mm_per_deg: float
    operating_temperature_c: float | None = None
    notes: list[str]
