"""Bodies of the usage domain: an axis's usage days, a site's calendar (its plan)."""

from datetime import UTC, date, datetime
from typing import Annotated

from pydantic import AfterValidator, ConfigDict, Field, StringConstraints, model_validator

from shimcast.schemas import EARLIEST, FUTURE_TOLERANCE, FiniteFloat, OutModel, StrictModel

MAX_USAGE_DAYS = 3660
"""Days one post may hold: ten years of one axis."""

MAX_TRAVEL_DEG_PER_DAY = 1e10
"""Above any rotary axis: 100 rpm of the load side around the clock is 5.2e7 ° a day."""

USAGE_MEASURES = ("running_h", "travel_deg", "reversals", "load_travel_deg")


def _not_in_the_future(value: date) -> date:
    # A plant east of UTC is a day ahead for part of the UTC day: one day's tolerance, as for
    # reading times (``schemas.FUTURE_TOLERANCE``).
    latest = (datetime.now(UTC) + FUTURE_TOLERANCE).date()
    if value > latest:
        raise ValueError(f"a date in the future (latest accepted: {latest.isoformat()})")
    if value < EARLIEST.date():
        raise ValueError(f"before {EARLIEST.date().isoformat()}")
    return value


UsageDate = Annotated[date, AfterValidator(_not_in_the_future)]
RunningH = Annotated[FiniteFloat, Field(ge=0, le=24, description="Hours the axis ran that day.")]
TravelDeg = Annotated[FiniteFloat, Field(ge=0, le=MAX_TRAVEL_DEG_PER_DAY)]
Reversals = Annotated[int, Field(strict=True, ge=0, le=2**31 - 1)]


class UsageDayIn(StrictModel):
    date: UsageDate
    running_h: RunningH | None = None
    travel_deg: TravelDeg | None = Field(default=None, description="Load-side travel, Σ |Δangle|.")
    reversals: Reversals | None = None
    load_travel_deg: TravelDeg | None = Field(
        default=None, description="Travel weighted by the drive load: Σ |Δangle| × load/100 %."
    )

    @model_validator(mode="after")
    def _one_measure(self) -> "UsageDayIn":
        if all(getattr(self, name) is None for name in USAGE_MEASURES):
            raise ValueError(f"a day needs at least one of {', '.join(USAGE_MEASURES)}")
        return self


def _dates_once(days: list[UsageDayIn]) -> list[UsageDayIn]:
    seen: set[date] = set()
    for day in days:
        if day.date in seen:
            raise ValueError(f"date {day.date.isoformat()} given twice")
        seen.add(day.date)
    return days


class UsageBatch(StrictModel):
    days: Annotated[
        list[UsageDayIn],
        Field(min_length=1, max_length=MAX_USAGE_DAYS),
        AfterValidator(_dates_once),
    ]


class UsageAccepted(OutModel):
    accepted: int = Field(description="Days stored (new or replacing).")
    replaced: int = Field(description="Of those, days that replaced a stored one.")


MAX_FLEET_USAGE_DAYS = 20_000
"""Days one fleet post may hold: a day of every axis of a 10,000-head fleet."""


class FleetUsageDayIn(UsageDayIn):
    """A usage day of any axis of the fleet, named by its head's serial and the axis."""

    serial: Annotated[str, StringConstraints(min_length=1, max_length=64)]
    axis: Annotated[str, StringConstraints(min_length=1, max_length=8)]


def _axis_dates_once(days: list[FleetUsageDayIn]) -> list[FleetUsageDayIn]:
    seen: set[tuple[str, str, date]] = set()
    for day in days:
        key = (day.serial, day.axis, day.date)
        if key in seen:
            raise ValueError(
                f"date {day.date.isoformat()} given twice for {day.serial!r} axis {day.axis!r}"
            )
        seen.add(key)
    return days


class FleetUsageBatch(StrictModel):
    days: Annotated[
        list[FleetUsageDayIn],
        Field(min_length=1, max_length=MAX_FLEET_USAGE_DAYS),
        AfterValidator(_axis_dates_once),
    ]


class FleetUsageAccepted(UsageAccepted):
    replaced_days: list[int] = Field(
        description="Indices into the posted ``days`` of those that replaced a stored day."
    )


class UsageDayOut(OutModel):
    date: date
    running_h: float | None
    travel_deg: float | None
    reversals: int | None
    load_travel_deg: float | None
    updated_at: datetime


MAX_EXCEPTIONS = 1000
MAX_EXCEPTION_DAYS = 3660
PlanHours = Annotated[FiniteFloat, Field(ge=0, le=24, description="Running hours in a day.")]
PlanDate = Annotated[date, Field(ge=EARLIEST.date(), le=date(2100, 12, 31))]


class CalendarException(StrictModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)

    from_: PlanDate = Field(alias="from", description="First day (inclusive).")
    to: PlanDate = Field(description="Last day (inclusive).")
    hours: PlanHours

    @model_validator(mode="after")
    def _ordered(self) -> "CalendarException":
        if self.to < self.from_:
            raise ValueError("'to' is before 'from'")
        if (self.to - self.from_).days >= MAX_EXCEPTION_DAYS:
            raise ValueError(f"an exception spans at most {MAX_EXCEPTION_DAYS} days")
        return self


class CalendarIn(StrictModel):
    hours_by_weekday: Annotated[
        list[PlanHours],
        Field(min_length=7, max_length=7, description="Planned hours, Monday first."),
    ]
    exceptions: Annotated[list[CalendarException], Field(max_length=MAX_EXCEPTIONS)] = []


class CalendarOut(OutModel):
    model_config = ConfigDict(from_attributes=True, populate_by_name=True)

    site: str
    hours_by_weekday: list[float]
    exceptions: list[CalendarException]
    updated_at: datetime


class HeadCalendarOut(OutModel):
    model_config = ConfigDict(from_attributes=True, populate_by_name=True)

    serial: str
    hours_by_weekday: list[float]
    exceptions: list[CalendarException]
    updated_at: datetime
