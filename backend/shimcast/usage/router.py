"""…/axes/{axis}/usage: what an axis did each day; /api/v1/sites/{site}/calendar: the plan."""

from datetime import date
from typing import Annotated

from fastapi import APIRouter, Depends, Path, Query

from shimcast import pipeline
from shimcast.auth.dependencies import require_scope
from shimcast.auth.principal import Principal
from shimcast.database import SessionDep
from shimcast.errors import Unprocessable, problem
from shimcast.fleet.dependencies import AxisDep, SerialPath
from shimcast.fleet.service import get_head, named_axes
from shimcast.guard import body_limit
from shimcast.schemas import Offset, Page, text_problem
from shimcast.usage import service
from shimcast.usage.schemas import (
    MAX_FLEET_USAGE_DAYS,
    MAX_USAGE_DAYS,
    CalendarIn,
    CalendarOut,
    FleetUsageAccepted,
    FleetUsageBatch,
    HeadCalendarOut,
    UsageAccepted,
    UsageBatch,
    UsageDayIn,
    UsageDayOut,
)

router = APIRouter(prefix="/api/v1/heads/{serial}/axes/{axis}", tags=["usage"])
read = [Depends(require_scope("read"))]
ingest = [Depends(require_scope("ingest"))]
calendar_router = APIRouter(prefix="/api/v1/sites/{site}", tags=["usage"])
head_calendar_router = APIRouter(prefix="/api/v1/heads/{serial}", tags=["usage"])
maintain = [Depends(require_scope("maintain"))]

USAGE_BYTES_PER_DAY = 400
"""A date and four numbers, pretty-printed, fit in 400 bytes."""
FLEET_USAGE_BYTES_PER_DAY = 500
"""A fleet day adds the serial (at most 64 characters) and the axis."""
fleet_router = APIRouter(prefix="/api/v1/usage", tags=["usage"])


@router.post("/usage", status_code=201, dependencies=ingest)
@body_limit(MAX_USAGE_DAYS * USAGE_BYTES_PER_DAY)
def post_usage(axis: AxisDep, body: UsageBatch, session: SessionDep) -> UsageAccepted:
    """Usage days of one axis, upserted by date (a stored day is replaced whole, counted in
    ``replaced``); the estimate is re-run on the new wear clock. A bad day is a 422 naming the
    field, and nothing of the batch is stored."""
    return UsageAccepted(**pipeline.add_usage(session, axis, body.days)._asdict())


@fleet_router.post("", status_code=201)
@body_limit(MAX_FLEET_USAGE_DAYS * FLEET_USAGE_BYTES_PER_DAY)
def post_fleet_usage(
    body: FleetUsageBatch,
    session: SessionDep,
    key: Annotated[Principal, Depends(require_scope("ingest"))],
) -> FleetUsageAccepted:
    """Usage days of many axes in one batch (a plant's nightly job): stored, each axis re-run
    once on its wear clock and judged, in one transaction, as ``POST …/axes/{axis}/usage``
    does for one axis. A day naming a head or axis that does not exist is a 422 and nothing
    is stored."""
    days = body.days
    axes = named_axes(session, days, "days", key.sites)
    parts: dict[tuple[str, str], tuple[list[UsageDayIn], list[int]]] = {}
    for i, day in enumerate(days):
        axis_days, batch_index = parts.setdefault((day.serial, day.axis), ([], []))
        axis_days.append(UsageDayIn.model_validate(day.model_dump(exclude={"serial", "axis"})))
        batch_index.append(i)
    groups = [(axes[name], part[0]) for name, part in parts.items()]
    replaced = pipeline.add_usage_groups(session, groups)
    replaced_days = sorted(
        i
        for part, flags in zip(parts.values(), replaced, strict=True)
        for i, flag in zip(part[1], flags, strict=True)
        if flag
    )
    return FleetUsageAccepted(
        accepted=len(days), replaced=len(replaced_days), replaced_days=replaced_days
    )


@router.get("/usage", dependencies=read)
def get_usage(
    axis: AxisDep,
    session: SessionDep,
    since: Annotated[date | None, Query()] = None,
    until: Annotated[date | None, Query()] = None,
    limit: Annotated[int, Query(ge=1, le=10_000)] = 100,
    offset: Offset = 0,
) -> Page[UsageDayOut]:
    """The axis's usage days, newest first."""
    return service.page(session, axis, limit, offset, since, until)


def site_from_path(
    site: Annotated[str, Path(min_length=1, max_length=200, description="The heads' site.")],
) -> str:
    trouble = text_problem(site)
    if trouble:
        raise Unprocessable([problem(["path", "site"], trouble)])
    return site


SiteDep = Annotated[str, Depends(site_from_path)]


@calendar_router.put("/calendar", dependencies=[Depends(require_scope("maintain"))])
def put_calendar(site: SiteDep, body: CalendarIn, session: SessionDep) -> CalendarOut:
    """The site's plan: running hours per weekday (Monday first) and dated exceptions (``to``
    inclusive, ``hours`` each day of the range), replacing the one before. The due dates of the
    site's axes on a usage clock follow it at once."""
    return CalendarOut.model_validate(pipeline.set_site_calendar(session, site, body))


@calendar_router.get("/calendar", dependencies=read)
def get_calendar(site: SiteDep, session: SessionDep) -> CalendarOut:
    """The site's plan; 404 when it has none."""
    return CalendarOut.model_validate(service.get_calendar(session, site))


def _head_calendar(serial: str, calendar) -> HeadCalendarOut:
    return HeadCalendarOut(
        serial=serial,
        hours_by_weekday=calendar.hours_by_weekday,
        exceptions=calendar.exceptions,
        updated_at=calendar.updated_at,
    )


@head_calendar_router.put("/calendar", dependencies=maintain)
def put_head_calendar(serial: SerialPath, body: CalendarIn, session: SessionDep) -> HeadCalendarOut:
    """The head's own plan, the body of the site calendar's; its axes' forecasts prefer it over
    their site's, at once."""
    head = get_head(session, serial)
    return _head_calendar(serial, pipeline.set_head_calendar(session, head, body))


@head_calendar_router.get("/calendar", dependencies=read)
def get_head_calendar(serial: SerialPath, session: SessionDep) -> HeadCalendarOut:
    """The head's own plan; 404 when it has none (its site's applies)."""
    head = get_head(session, serial)
    return _head_calendar(serial, service.get_head_calendar(session, head))


@head_calendar_router.delete("/calendar", status_code=204, dependencies=maintain)
def delete_head_calendar(serial: SerialPath, session: SessionDep) -> None:
    """Drop the head's own plan: its site's applies again; 404 when it has none."""
    pipeline.drop_head_calendar(session, get_head(session, serial))
