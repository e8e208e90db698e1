"""Types shared by every domain's schemas: finite floats, checked times, list pages."""

import re
from datetime import UTC, datetime, timedelta
from typing import Annotated, Generic, TypeVar

from fastapi import Path, Query
from pydantic import AfterValidator, AwareDatetime, BaseModel, BeforeValidator, ConfigDict, Field

from shimcast.core.units import ARCSEC_PER_DEG

ISO_DATE = re.compile(r"^\d{4}-\d{2}-\d{2}")
FUTURE_TOLERANCE = timedelta(days=1)
"""How far ahead of the server clock a measured time may lie (clock skew of a gateway)."""
EARLIEST = datetime(2000, 1, 1, tzinfo=UTC)
"""Anything earlier is a unit or clock error: no such drive was monitored then."""

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]


def _below_one_degree(value_deg: float) -> float:
    if value_deg < 1:
        return value_deg
    if value_deg < ARCSEC_PER_DEG:
        raise ValueError(
            f"must be below 1 degree; {value_deg:g} looks like arc-seconds: send "
            f"{value_deg / ARCSEC_PER_DEG:.6g} ({value_deg:g}″ / 3600)"
        )
    raise ValueError("must be below 1 degree (backlash is given in degrees)")


BacklashDeg = Annotated[
    FiniteFloat,
    Field(ge=0, json_schema_extra={"exclusiveMaximum": 1}),
    AfterValidator(_below_one_degree),
]
"""A backlash in degrees, 0 ≤ β < 1; a value of 1 or more is answered with the arc-seconds hint
(calibrators report ″, the API takes °)."""


def _iso_text(value: object) -> object:
    # Pydantic would also take epoch numbers (and digit strings); the contract says ISO 8601.
    if isinstance(value, datetime) or (isinstance(value, str) and ISO_DATE.match(value)):
        return value
    raise ValueError("must be an ISO 8601 time with a zone")


def _in_monitored_range(value: datetime) -> datetime:
    try:
        value = value.astimezone(UTC)
    except OverflowError:
        raise ValueError("lies outside the representable range") from None
    if value < EARLIEST:
        raise ValueError("lies before 2000-01-01")
    if value - datetime.now(UTC) > FUTURE_TOLERANCE:
        raise ValueError("lies more than a day in the future")
    return value


PastTime = Annotated[AwareDatetime, BeforeValidator(_iso_text), AfterValidator(_in_monitored_range)]
"""An ISO 8601 time with a zone, from 2000 on and at most a day ahead of the server clock,
normalised to UTC."""

PLAN_HORIZON = timedelta(days=10 * 366)
"""How far ahead work may be planned: further is a typing error, not a plan."""


def _in_plan_range(value: datetime) -> datetime:
    try:
        value = value.astimezone(UTC)
    except OverflowError:
        raise ValueError("lies outside the representable range") from None
    if value < EARLIEST:
        raise ValueError("lies before 2000-01-01")
    if value - datetime.now(UTC) > PLAN_HORIZON:
        raise ValueError("lies more than ten years ahead")
    return value


PlanTime = Annotated[AwareDatetime, BeforeValidator(_iso_text), AfterValidator(_in_plan_range)]
"""An ISO 8601 time with a zone for planned work: from 2000 to ten years ahead, in UTC."""

MAX_ID = 2**31 - 1
"""Ids and offsets above this cannot exist (32-bit keys); they are rejected before any query."""


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid")


class OutModel(BaseModel):
    model_config = ConfigDict(from_attributes=True)


ItemT = TypeVar("ItemT")


class Page(BaseModel, Generic[ItemT]):
    total: int
    items: list[ItemT]


Offset = Annotated[int, Query(ge=0, le=MAX_ID)]
Id = Annotated[int, Path(ge=1, le=MAX_ID)]
